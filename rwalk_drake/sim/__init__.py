"""The simulated walk.

The Diagram, its small LeafSystems (CoM, plan log, pushes), the replay, one
rollout and its objective J.
"""
