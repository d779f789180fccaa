"""Figures of walks and tunings (matplotlib, Agg backend)."""
