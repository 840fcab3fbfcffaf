"""Analyses of a model: upright and steady configurations, linear stability, simulation,
the CombiJoint fit (docs/models.md)."""
