"""The columns of the law table, params[material_a, material_b, column] (`table.py`): one layout for every law,
each filling the columns it uses (a law that needs a parameter none of these holds adds a column here)."""
LAW, KN, KS, DAMP, MU, MU_ROLL, E_STAR, G_STAR = range(8)
N_COLUMNS = 8
