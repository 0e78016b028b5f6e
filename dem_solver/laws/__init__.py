"""Contact laws: force from overlap and overlap rate, one module per law."""
