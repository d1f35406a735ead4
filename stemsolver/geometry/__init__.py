"""Vector algebra of rotations in the plane and in space, and polygonal curves by arc length."""
