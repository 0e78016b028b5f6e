"""The engine's arguments as records (named tuples), each field named as the solver's state calls it.

The solver builds each record from its state by field name and the kernels read the fields by name, so two
arrays of the same dtype and shape can no longer be swapped by position (a record passed in another's place
fails to compile: its fields are not there), and the checkpoint's list of arrays is read off the records
(`STATE_FIELDS`). Named tuples rather than structrefs: the kernels are called from Python, where a structref's
fields are read through getters that numba compiles anew in every process.
"""
from collections import namedtuple

_state: list[str] = []


def _record(name: str, state: tuple, settings: tuple = ()):
    """A record of the fields `state` (they evolve in a run: checkpointed) and `settings` (they follow from the
    scene, or from the state, each window)."""
    _state.extend(state)
    return namedtuple(name, state + settings, module=__name__)


Spheres = _record("Spheres", ("pos", "vel", "omega", "radius", "mass", "material", "kinematic"),
                  ("inv_mass", "inv_inertia"))
# the window's contact table, integration and list skin, and where the run is; friction the spheres'
Run = _record("Run", (), ("params", "gravity", "cundall", "dt", "n_steps", "first_step", "skin", "rolling",
                          "friction", "built"))
# wall_vel and wall_step (n_steps, nw, 3): each step's velocity (at the half step before it) and displacement;
# wall_active 1 for a wall that moves, 0 for one that waits for the particles to rest (wall_waits) and has not started
Walls = _record("Walls", ("wall_point", "wall_active"), ("wall_normal", "wall_vel", "wall_step", "wall_mat",
                                                          "wall_waits", "wall_gap"))
# the facets move from u_start to u_end across the window, a rigid body's (vert_body >= 0) by body_* (n_steps,
# n_bodies, ...): rot and centre its pose, vel and omega its velocity field at the half step before (vel + omega x
# (x - centre), solver._kinematics); depth the spheres' depth behind a facet
Facets = _record("Facets", ("u_start",), ("vert_local", "u_end", "vert_body", "body_rot", "body_centre", "body_vel",
                                          "body_omega", "tri", "facet_mat", "vf_start", "vf_list", "depth"))
# the spheres' neighbour lists with their tangential histories, and the positions they were built at
Lists = _record("Lists", ("pair_i", "pair_j", "hist_ss", "cand_start", "cand_facet", "hist_sf", "wcand_start",
                          "wcand_wall", "hist_sw", "ref_pos", "ref_vert", "ref_wall"))
# the spheres' facet rows' last force, contact point, normal, barycentric weights and overlap
Contacts = _record("Contacts", ("c_force", "c_point", "c_normal", "c_weight", "c_overlap"))
# the last step's forces, and the energy balance (energy.py), written in place
Forces = _record("Forces", ("vertex_force_last", "wall_force_last", "sphere_force_last", "energy"))
# The stops (stops.py), every one for every shape: the groups a force limit sums, the limits (0: off), the rest
# rule (speed, steps held, whether resting stops the run) and whether the deepest penetration stops it; pen: the
# deepest penetration so far, this step's, the step it happened at, the steps every particle has been at rest
Stop = _record("Stop", ("sphere_in_group", "pen"),
               ("wall_in_group", "facet_in_group", "body_in_group", "force_limit", "kinetic_limit", "unbalanced_limit",
                "rest_speed", "rest_steps", "rest_stop", "peak_stop", "check_from_step", "peak"))
# The facet contacts at the deepest penetration (stop.penetration_peak; Stop.peak): the vertex forces, the
# polyhedra's facet rows (as BodyRows has them) and the spheres' (as Lists and Contacts have them)
Peak = _record("Peak", ("vertex_force_peak", "pk_facet", "pk_contact", "pk_force", "pk_footprint", "pk_count",
                        "pk_cand_start", "pk_cand_facet", "pk_c_force", "pk_c_point", "pk_c_normal", "pk_c_weight",
                        "pk_c_overlap"))
# The effects a scene may switch on, each a record of its own: the facets' wear (wear.py) with Archard's
# coefficient and each facet's hardness, the parallel bonds (bonds.py), the loads' share per sphere and per
# polyhedron at full strength (n_loads, n, 3) and their strength at each step (n_steps, n_loads), the drives' limits
Wear = _record("Wear", ("wear",), ("wear_coefficient", "facet_hardness"))
Bonds = _record("Bonds", ("bond_pair", "bond_param", "bond_state", "bond_intact", "bond_log"), ("bond_weight",))
Loads = _record("Loads", (), ("sphere_load", "body_load", "load_factor"))
# Each None where the scene has not got it: a kernel takes the effect's record as an argument and returns at once
# for None, a branch numba prunes on the argument's type, so a scene compiles the code of its own effects only.
# The drives' limits (drives.py): each drive's force and torque limit (inf: none), the last step's force and torque
# on it (their magnitudes), whether they hold it in the next step, the steps it has been held in this window
Drives = _record("Drives", ("drive_force", "drive_torque", "drive_held", "drive_held_steps"),
                 ("drive_force_limit", "drive_torque_limit"))
Effects = namedtuple("Effects", ("wear", "bonds", "loads", "drives"), module=__name__)
# The polyhedra (poly_phases.py): centroid, velocity, orientation, angular momentum (world, half a step
# behind) and angular velocity; their shapes (polyhedra/shape.py), mass
# properties, clipping workspaces and the facets' regions for them
Bodies = _record("Bodies", ("p_pos", "p_vel", "p_quat", "p_angmom", "p_omega"),
                 ("p_mass", "p_inv_inertia", "p_material", "p_friction", "body_vertices", "body_normals",
                  "body_offsets", "face_start", "face_index", "vbeg", "fbeg", "ibeg", "bound_radius",
                  "world_vertices", "world_normals", "world_offsets", "ws_facet", "ws_pair", "edge_dir",
                  "vertex_partner", "facet_neighbours", "poly_depth"))
# the polyhedra's contact rows: pairs, facet rows, wall histories, polyhedron-sphere rows, the positions the
# lists were built at, the facet rows' forces and footprints
# a scene's polyhedra: None where it has none (and then none of their code is compiled)
Polyhedra = namedtuple("Polyhedra", ("bodies", "rows"), module=__name__)
BodyRows = _record("BodyRows", ("pp_i", "pp_j", "hist_pp", "pp_cache", "pf_start", "pf_facet", "hist_pf", "hist_pw",
                                "p_ref_pos", "ps_body", "ps_sphere", "hist_ps", "pf_force", "pf_weight",
                                "pf_contact", "pf_footprint", "pf_count", "p_force_last"))

STATE_FIELDS = tuple(_state)

# The records the engine builds a step from, for the contact kernels: nothing in them is checkpointed.
# The facets and the walls where they are at this step (verts, vert_vel, vert_omega and facet_normal written in
# place each step, wall_vel the step's row of Walls.wall_vel); vert_vel and vert_omega: the velocity there and the
# angular velocity of the vertex's rigid body (zero for none) at the half step before; depth as in Facets
Surface = namedtuple("Surface", ("verts", "vert_vel", "vert_omega", "tri", "facet_normal", "facet_mat", "vf_start",
                                 "vf_list", "depth"), module=__name__)
Planes = namedtuple("Planes", ("wall_point", "wall_normal", "wall_vel", "wall_mat"), module=__name__)
# made anew with each list (sphere_phases.list_rows): the pairs by sphere (collider.pairs_by_particle) and a step's
# force on the first sphere of each pair, the torques on both, and the force of each wall row on its sphere's wall
ListRows = namedtuple("ListRows", ("p_start", "p_entries", "pair_force", "torque_i", "torque_j", "wall_force"),
                      module=__name__)
# a step's total force and torque on each sphere; ext_*: what comes from outside the sphere kernels (bonds,
# loads, polyhedra; no rows for none); block_move2: each sphere block's largest squared move since the lists;
# block_energy: each block's energies and powers of the step (sphere_energy.py)
Totals = namedtuple("Totals", ("force", "torque", "ext_force", "ext_torque", "block_move2", "block_energy"),
                    module=__name__)
# each bond's force on its first sphere and torques on both, a step's (sphere_bond.py)
BondForces = namedtuple("BondForces", ("force", "torque_i", "torque_j"), module=__name__)


def from_state(record, state: dict, **rest):
    """A record of the state's arrays of its field names, the others from `rest`."""
    return record(**{name: rest[name] if name in rest else state[name] for name in record._fields})
# The polyhedra's step records (poly_phases.py): the bodies as the contact kernels read them (Bodies' arrays, by
# shorter names), and the rows of their contacts, made anew with each list: polyhedron pairs (force on the
# first body, torques on both, the contact: volume, centroid, normal, area; cache: the separating planes), the
# bodies' facet rows (poly_facet.py: the facets' plane groups, footprints, contacts and patches), the rows of
# each body against each wall (b * n_walls + w, with each row's elastic energy) and polyhedron-sphere rows
# a body's frame in its own axes and in the world's (polyhedra/shape.py:update_bodies writes the world's)
Frames = namedtuple("Frames", ("body_vertices", "body_normals", "body_offsets", "vbeg", "fbeg", "world_vertices",
                               "world_normals", "world_offsets"), module=__name__)
Shapes = namedtuple("Shapes", ("pos", "quat", "vel", "omega", "radius", "mass", "material", "body_vertices",
                               "body_normals", "body_offsets", "face_start", "face_index", "vbeg", "fbeg", "ibeg",
                               "world_vertices", "world_normals", "world_offsets"), module=__name__)
PolyPairs = namedtuple("PolyPairs", ("pair_i", "pair_j", "hist", "cache", "force", "torque_i", "torque_j",
                                     "contact"), module=__name__)
FacetRows = namedtuple("FacetRows", ("start", "facet", "plane", "plane_count", "normals", "offsets", "verts",
                                     "vert_vel", "tri", "neighbours", "facet_mat", "hist", "weight", "footprints",
                                     "footprint_count", "contact", "force", "torque", "members", "in_patch"),
                       module=__name__)
WallRows = namedtuple("WallRows", ("hist", "force", "torque", "elastic"), module=__name__)
CrossRows = namedtuple("CrossRows", ("body", "sphere", "hist", "force", "torque_body", "torque_sphere"),
                       module=__name__)
# the clip workspaces of one lane (polyhedra/clip.py): a facet row's, a shared plane's, a pair's
Workspaces = namedtuple("Workspaces", ("facet", "plane", "pair"), module=__name__)
# The polyhedra's rows made anew with each list (poly_phases.rebuild): BodyRows' list arrays with each row's
# step arrays (pair forces, torques and contacts, the facet rows' owners, forces, torques, patch members, the
# polyhedron-sphere rows' forces and torques)
PolyLists = namedtuple("PolyLists", ("pp_i", "pp_j", "hist_pp", "pp_cache", "pair_force", "torque_i", "torque_j",
                                     "pp_contact", "pf_start", "pf_facet", "pf_owner", "hist_pf", "pf_force",
                                     "pf_weight", "pf_torque", "pf_members", "pf_in_patch", "pf_contact",
                                     "footprints", "fp_count", "ps_body", "ps_sphere", "hist_ps", "ps_force",
                                     "ps_torque_body", "ps_torque_sphere"), module=__name__)
# The polyhedra's arrays for a window (poly_phases.window_work), written in place each step: force and torque
# of each body, the torque and the angular velocity and momentum at the step's start and end (the energy's
# powers), the wall rows' force, torque and elastic energy, the facets' regions for polyhedra and their plane
# groups, which facets move, the clip workspaces and the parallel lanes' banks of them
PolyWork = namedtuple("PolyWork", ("force", "torque", "contact_torque", "omega_before", "ang_mom_before",
                                   "omega_after", "w_force", "w_torque", "w_elastic", "facet_normals", "facet_offsets",
                                   "facet_plane", "plane_count", "every_facet", "facet_moving", "workspaces",
                                   "bank_facet", "bank_plane", "bank_pair", "rot_bank"), module=__name__)
