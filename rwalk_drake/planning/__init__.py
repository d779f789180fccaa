"""The pattern generator.

LIPM prediction, gait timing, the walking QP, the plan, and the LeafSystem.
"""
