"""Contact laws: force from overlap, overlap rate and tangential history, one module per law.

`table.py` turns the scene's materials and per-pair laws into one parameter array indexed by material pair;
`pair.py` evaluates the law of a pair, so the contact kernels never branch on the scene.
"""
