"""DEM-FEM co-simulation: the coupling master, its transport, mapping and schemes."""
