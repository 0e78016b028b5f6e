"""Contact detection and force for each pair of shapes, one module per pair."""
