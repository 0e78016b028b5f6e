"""Convex polyhedral particles: shapes and mass properties, half-space clipping, rigid-body rotation."""
