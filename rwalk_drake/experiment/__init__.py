"""Experiments on the walk: the disturbance scenarios and one evaluation of a weight setting."""
