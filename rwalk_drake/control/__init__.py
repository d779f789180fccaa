"""The whole-body controller.

The internal SAP model, the tracking cost, the iLQG problem, and the LeafSystem.
"""
