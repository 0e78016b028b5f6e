"""The `[dem]` section: materials, contact laws per material pair, bodies, generation, stop conditions."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

from ..spherefiles import SUFFIXES
from .core import SceneError, spec
from .motion import MotionSpec, check_drive

DEFAULT_MATERIAL = "default"
SPHERE_RESTITUTION = 0.5   # what a sphere law's dashpot takes where the scene gives no restitution


@dataclass(kw_only=True)
class MaterialSpec:
    name: str = spec(doc="name the bodies and contact pairs refer to")
    density: Optional[float] = spec(None, doc="density of particles of this material", unit="kg/m^3", gt=0)
    young: Optional[float] = spec(None, doc="Young's modulus (Hertz-Mindlin); left out: rigid", unit="Pa", gt=0)
    poisson: float = spec(0.25, doc="Poisson's ratio (Hertz-Mindlin)", ge=0, lt=0.5)
    hardness: Optional[float] = spec(None, doc="hardness of a facet material (Archard's wear, dem.wear)",
                                     unit="Pa", gt=0)


@dataclass(kw_only=True)
class ContactSpec:
    """The keys every law shares; a law's own (its stiffnesses, say) are declared by the law's module in the
    DEM's laws package and checked by the master's pre-flight, which knows the laws."""
    materials: list[str] = spec(doc="the material pair this law applies to (in [dem.contact]: every pair not "
                                "listed in [[dem.contact_pairs]])", factory=list)
    law: str = spec("linear", doc="the contact law, by name; its own keys are listed under its name below")
    restitution: Optional[float] = spec(None, doc="coefficient of normal restitution (left out: 0.5 for the "
                                        "laws of spheres, no dashpot for the volumetric law)", gt=0, le=1)
    friction: float = spec(0.0, doc="Coulomb friction coefficient (0: no friction, no tangential history)", ge=0)
    rolling_friction: float = spec(0.0, doc="rolling resistance coefficient (torque = mu_r R* F_n)", ge=0)
    parameters: dict = spec(doc="the law's own keys, written in line with the others", factory=dict, rest=True)

    @property
    def sphere_restitution(self) -> float:
        return SPHERE_RESTITUTION if self.restitution is None else self.restitution

    def check(self, path: str) -> None:
        if self.materials and len(self.materials) != 2:
            raise SceneError(f"{path}.materials must name two materials, got {len(self.materials)}")


@dataclass(kw_only=True)
class SphereSpec:
    radius: float = spec(doc="sphere radius", unit="m", gt=0)
    density: Optional[float] = spec(None, doc="sphere density; left out: the material's", unit="kg/m^3", gt=0)
    material: str = spec(DEFAULT_MATERIAL, doc="material name")
    position: list[float] = spec(doc="centre", unit="m", length=3)
    velocity: list[float] = spec(doc="initial velocity", unit="m/s", length=3, factory=lambda: [0.0, 0.0, 0.0])
    angular_velocity: list[float] = spec(doc="initial angular velocity", unit="rad/s", length=3,
                                         factory=lambda: [0.0, 0.0, 0.0])
    kinematic: bool = spec(False, doc="moves at its prescribed velocity whatever the forces (an indenter)")
    group: str = spec("", doc="body group for forces and stop conditions")


@dataclass(kw_only=True)
class VoronoiSpec:
    size: list[float] = spec(doc="bounding box of the grain along x, y, z", unit="m", length=3)
    aspect: float = spec(1.0, doc="elongation: the x extent times aspect, y and z divided by sqrt(aspect) "
                         "(the box's volume kept)", gt=0)
    seed: int = spec(0, doc="random seed of the nuclei and the orientation", ge=0)


@dataclass(kw_only=True)
class PolyhedronSpec:
    voronoi: Optional[VoronoiSpec] = spec(None, doc="a random convex grain (Voronoi cell), or give vertices")
    vertices: list[list[float]] = spec(doc="the grain as the convex hull of these points, placed as given "
                                       "(position then moves its centroid)", unit="m", factory=list)
    position: Optional[list[float]] = spec(None, doc="centroid; left out: where the geometry puts it (a Voronoi "
                                           "grain: its bounding box centred at the origin)", unit="m", length=3)
    lowest_z: Optional[float] = spec(None, doc="if given, the body is moved along z so that its lowest vertex "
                                     "is at this height", unit="m")
    velocity: list[float] = spec(doc="initial velocity", unit="m/s", length=3, factory=lambda: [0.0, 0.0, 0.0])
    angular_velocity: list[float] = spec(doc="initial angular velocity", unit="rad/s", length=3,
                                         factory=lambda: [0.0, 0.0, 0.0])
    material: str = spec(DEFAULT_MATERIAL, doc="material name (its density is needed)")
    group: str = spec("", doc="body group for forces and stop conditions")

    def check(self, path: str) -> None:
        if (self.voronoi is None) == (not self.vertices):
            raise SceneError(f"{path} needs exactly one of voronoi or vertices")
        if self.vertices and (len(self.vertices) < 4 or any(len(v) != 3 for v in self.vertices)):
            raise SceneError(f"{path}.vertices must be at least 4 points [x, y, z]")


@dataclass(kw_only=True)
class WallSpec:
    point: list[float] = spec(doc="a point of the plane", unit="m", length=3)
    normal: list[float] = spec(doc="outward normal (towards the particles)", length=3)
    velocity: list[float] = spec(doc="prescribed velocity (a press plate); the same as motion.velocity",
                                 unit="m/s", length=3, factory=lambda: [0.0, 0.0, 0.0])
    motion: MotionSpec = spec(doc="prescribed motion: velocity, oscillation or a table of positions (a plane "
                              "does not turn: a turning surface is a mesh)", factory=MotionSpec)
    material: str = spec(DEFAULT_MATERIAL, doc="material name")
    group: str = spec("", doc="body group for forces and stop conditions")
    start: Literal["now", "at_rest"] = spec("now", doc="when it starts moving: at once, or once every "
                                            "particle is at rest (stop.rest_speed), e.g. a press after settling")
    start_gap: Optional[float] = spec(None, doc="when it starts, it is put this far in front of the particles' "
                                      "extreme point along its normal (a press plate just above the rock)",
                                      unit="m", ge=0)

    def check(self, path: str) -> None:
        if math.hypot(*self.normal) == 0.0:
            raise SceneError(f"{path}.normal must not be the zero vector")
        _one_velocity(self, path)
        if self.motion.turns:
            raise SceneError(f"{path}.motion turns the wall: a plane only translates (a turning surface is a "
                             "[[dem.meshes]] entry)")
        if self.start == "at_rest" and self.rigid_motion.moves and not _constant_velocity(self.rigid_motion):
            raise SceneError(f"{path}.motion: a wall that starts at rest moves at a constant velocity only")
        if self.motion.torque_limit is not None:
            raise SceneError(f"{path}.motion.torque_limit: a wall does not turn (its drive has a force_limit)")
        check_drive(self.rigid_motion, f"{path}.motion")

    @property
    def rigid_motion(self) -> MotionSpec:
        return self.motion.moving_as(self.velocity)


def _one_velocity(item, path: str) -> None:
    if any(item.velocity) and item.motion.moves:
        raise SceneError(f"{path}.velocity and {path}.motion both move it: give the velocity as motion.velocity")


def _constant_velocity(motion: MotionSpec) -> bool:
    return not (any(motion.angular_velocity) or motion.oscillation is not None or motion.table is not None)


@dataclass(kw_only=True)
class MeshSpec:
    file: str = spec(doc="surface mesh file meshio reads (STL, OBJ, VTU, ...), triangles, outward normals "
                     "(relative paths: from the scene file's folder)")
    scale: float = spec(1.0, doc="factor applied to the file's coordinates", gt=0)
    offset: list[float] = spec(doc="translation after scaling", unit="m", length=3, factory=lambda: [0.0, 0.0, 0.0])
    flip_normals: bool = spec(False, doc="reverse the triangles' orientation (inward-facing files)")
    velocity: list[float] = spec(doc="prescribed velocity; the same as motion.velocity", unit="m/s", length=3,
                                 factory=lambda: [0.0, 0.0, 0.0])
    motion: MotionSpec = spec(doc="prescribed rigid motion: velocity, rotation about a centre, oscillation, or a "
                              "motion table", factory=MotionSpec)
    material: str = spec(DEFAULT_MATERIAL, doc="material name")
    group: str = spec("", doc="body group for forces and stop conditions")

    def check(self, path: str) -> None:
        _one_velocity(self, path)
        check_drive(self.rigid_motion, f"{path}.motion")

    @property
    def rigid_motion(self) -> MotionSpec:
        return self.motion.moving_as(self.velocity)


@dataclass(kw_only=True)
class FacetMeshSpec:
    file: str = spec(doc="surface mesh file meshio reads (STL, OBJ, VTU, ...): a triangulation of the FE body's "
                     "coupling surface that need not match the FE mesh (relative paths: from the scene file's "
                     "folder)")
    scale: float = spec(1.0, doc="factor applied to the file's coordinates", gt=0)
    offset: list[float] = spec(doc="translation after scaling", unit="m", length=3, factory=lambda: [0.0, 0.0, 0.0])
    flip_normals: bool = spec(False, doc="reverse the triangles' orientation (inward-facing files)")

    def check(self, path: str) -> None:
        if not Path(self.file).is_file():
            raise SceneError(f"{path}.file: mesh file {self.file!r} does not exist")


@dataclass(kw_only=True)
class SphereFileSpec:
    """Spheres read from a file, one material for all (cosim_common/spherefiles.py: .npz, .csv, or a point cloud
    .vtu such as the DEM's own particles_*.vtu)."""
    file: str = spec(doc="the table of spheres: .npz (position, radius; optionally velocity, angular_velocity, "
                     "or a DEM checkpoint's pos, radius, vel, omega), .csv (header x,y,z,radius; optionally "
                     "vx,vy,vz and wx,wy,wz) or .vtu/.vtk (points with point data radius; optionally velocity, "
                     "angular_velocity) (relative paths: from the scene file's folder)")
    offset: list[float] = spec(doc="translation of every centre", unit="m", length=3,
                               factory=lambda: [0.0, 0.0, 0.0])
    material: str = spec(DEFAULT_MATERIAL, doc="material name")
    density: Optional[float] = spec(None, doc="the spheres' density; left out: the material's", unit="kg/m^3", gt=0)
    group: str = spec("", doc="body group for forces and stop conditions")

    def check(self, path: str) -> None:
        if Path(self.file).suffix.lower() not in SUFFIXES:
            raise SceneError(f"{path}.file: {self.file!r} is none of the formats read ({', '.join(SUFFIXES)})")
        if not Path(self.file).is_file():
            raise SceneError(f"{path}.file: sphere file {self.file!r} does not exist")


@dataclass(kw_only=True)
class GenerateSpec:
    region: Literal["box", "mesh"] = spec("box", doc="fill a box, or the inside of a closed surface mesh")
    lo: list[float] = spec(doc="box lower corner (region box; for mesh: filled from the mesh's bounds)", unit="m",
                           length=3, factory=lambda: [0.0, 0.0, 0.0])
    hi: list[float] = spec(doc="box upper corner", unit="m", length=3, factory=lambda: [0.0, 0.0, 0.0])
    file: str = spec("", doc="closed surface mesh (region mesh; relative paths: from the scene file's folder)")
    count: int = spec(doc="number of spheres wanted (fewer if they do not fit: a warning)", gt=0)
    radius_min: float = spec(doc="smallest radius (uniform distribution)", unit="m", gt=0)
    radius_max: float = spec(doc="largest radius", unit="m", gt=0)
    material: str = spec(DEFAULT_MATERIAL, doc="material name")
    velocity: list[float] = spec(doc="initial velocity", unit="m/s", length=3, factory=lambda: [0.0, 0.0, 0.0])
    seed: int = spec(0, doc="random seed", ge=0)
    rate: float = spec(0.0, doc="inflow: spheres per second inserted into the region (0: all at the start)",
                       unit="1/s", ge=0)

    def check(self, path: str) -> None:
        if self.radius_max < self.radius_min:
            raise SceneError(f"{path}.radius_max must be >= radius_min")
        if self.region == "box" and any(h - lo < 2 * self.radius_max for lo, h in zip(self.lo, self.hi)):
            raise SceneError(f"{path}: the box lo..hi must be wider than a particle diameter along every axis")
        if self.region == "mesh" and not self.file:
            raise SceneError(f"{path}.file must name the closed surface mesh")


@dataclass(kw_only=True)
class StopSpec:
    force_group: str = spec("", doc="body group whose total force magnitude ends the run")
    force_limit: Optional[float] = spec(None, doc="stop when the group's force reaches this", unit="N", gt=0)
    kinetic_energy_below: Optional[float] = spec(None, doc="stop when the kinetic energy is below this",
                                                 unit="J", gt=0)
    unbalanced_force_below: Optional[float] = spec(None, doc="stop when mean |net force| / mean |contact force| "
                                                   "is below this", gt=0)
    min_time: float = spec(0.0, doc="equilibrium checks start after this time", unit="s", ge=0)
    rest_speed: float = spec(1e-4, doc="a particle is at rest when its centre and every point of it move "
                             "slower than this (the rest stop, walls that start at_rest)", unit="m/s", gt=0)
    rest_duration: float = spec(1e-3, doc="particles are at rest once slower than rest_speed for this long "
                                "(a bounce's apex is slow only for an instant)", unit="s", gt=0)
    at_rest: bool = spec(False, doc="stop when every particle is at rest")
    penetration_peak: bool = spec(False, doc="stop once the deepest penetration into a facet (of a polyhedron: "
                                  "its deepest vertex behind the facet's plane; of a sphere: its overlap) has "
                                  "passed (fallen to half its maximum, or contact lost); the facet forces "
                                  "reported are those of the step of deepest penetration")

    def check(self, path: str) -> None:
        if self.force_limit is not None and not self.force_group:
            raise SceneError(f"{path}.force_group must name the group force_limit applies to")


@dataclass(kw_only=True)
class GuardSpec:
    """The stability guard: after each window the DEM checks that the run has not blown up (dem_solver/guard.py)
    and stops it with what went wrong, where, and what to change, the last good window written."""
    enabled: bool = spec(True, doc="check every window (false: no checks, a blow-up runs on)")
    energy_error: float = spec(0.05, doc="largest energy balance error, and the most the dissipation may run "
                               "negative, as a fraction of the energy the scene was given (at the start, by "
                               "gravity, the walls, meshes, FE facets and loads), which a blow-up cannot inflate "
                               "(sound runs reach 0.018 in a contact's course: a volumetric flat-face impact, an "
                               "undamped bonded pair)", gt=0)
    max_overlap: float = spec(0.25, doc="largest sphere overlap over the smaller radius (sphere pairs, walls, "
                              "facets): beyond it the contact laws are out of their range", gt=0)
    max_depth: float = spec(0.5, doc="largest depth of a polyhedron's overlap (its deepest vertex behind a wall "
                            "or a facet it overlaps) over the body's diameter", gt=0)
    speed_margin: float = spec(10.0, doc="a particle may move at most this times the scene's own speed (the "
                               "fastest start, wall, mesh or FE facet, and free fall over the scene's height)",
                               gt=1)
    step_margin: float = spec(1.0, doc="the step may be at most this times the critical step of the contacts "
                              "that exist at a window's end (each particle's summed contact stiffness)", gt=0)
    on_trip: Literal["stop", "halve_step"] = spec("stop", doc="what a trip does: stop the run (the last good "
                                                  "window written, to resume from), or undo the window and run it "
                                                  "again at half the step (whole steps per window kept)")
    min_step: float = spec(1.0 / 64.0, doc="halve_step: the smallest step, a fraction of the planned one; a trip "
                           "there stops the run", gt=0, le=1)
    grow_after: int = spec(10, doc="halve_step: the step doubles back towards the planned one after this many "
                           "windows without a trip", ge=1)

@dataclass(kw_only=True)
class WearSpec:
    coefficient: float = spec(doc="Archard's dimensionless wear coefficient k: a facet loses k F_n ds / H of "
                              "volume over a slip ds of a contact pressing on it with F_n (H its material's "
                              "hardness)", gt=0)


@dataclass(kw_only=True)
class PackSpec:
    """A dense random packing of a region, made by growing the spheres' radii with relaxation (packing.py)."""
    region: Literal["box", "cylinder"] = spec("box", doc="a box lo..hi, or the cylinder whose axis runs from lo to "
                                              "hi")
    lo: list[float] = spec(doc="the box's lower corner, or the centre of the cylinder's first end", unit="m",
                           length=3)
    hi: list[float] = spec(doc="the box's upper corner, or the centre of the cylinder's other end", unit="m",
                           length=3)
    cylinder_radius: Optional[float] = spec(None, doc="the cylinder's radius (region cylinder)", unit="m", gt=0)
    # no default: what a region packs to depends on its size against the radii (a bulk specimen 0.55 in seconds,
    # above about 0.57 the relaxation stalls; a box a few radii wide less), so the scene says it
    solid_fraction: float = spec(doc="the spheres' volume over the region's (about 0.55 at most in bulk, less in "
                                 "a region a few radii wide)", gt=0, le=0.64)
    radius_min: float = spec(doc="smallest radius (uniform distribution)", unit="m", gt=0)
    radius_max: float = spec(doc="largest radius", unit="m", gt=0)
    material: str = spec(DEFAULT_MATERIAL, doc="material name")
    seed: int = spec(0, doc="random seed", ge=0)

    def check(self, path: str) -> None:
        if self.radius_max < self.radius_min:
            raise SceneError(f"{path}.radius_max must be >= radius_min")
        if self.region == "cylinder" and self.cylinder_radius is None:
            raise SceneError(f"{path}.cylinder_radius is needed for region = 'cylinder'")
        if self.region == "box" and self.cylinder_radius is not None:
            raise SceneError(f"{path}.cylinder_radius is for region = 'cylinder'")
        size = [h - lo for lo, h in zip(self.lo, self.hi)]
        if self.region == "box" and any(d < 4 * self.radius_max for d in size):
            raise SceneError(f"{path}: the box lo..hi must be at least 4 largest radii wide along every axis")
        if self.region == "cylinder" and (math.dist(self.lo, self.hi) < 4 * self.radius_max
                                          or self.cylinder_radius < 2 * self.radius_max):
            raise SceneError(f"{path}: the cylinder must be at least 4 largest radii long and wide")


@dataclass(kw_only=True)
class GripSpec:
    """Spheres held and moved as one: a tension test's grips, a bonded body's clamp."""
    lo: list[float] = spec(doc="lower corner of the box the grip's spheres have their centres in at the start",
                           unit="m", length=3)
    hi: list[float] = spec(doc="upper corner of that box", unit="m", length=3)
    velocity: list[float] = spec(doc="the grip's constant velocity", unit="m/s", length=3,
                                 factory=lambda: [0.0, 0.0, 0.0])
    group: str = spec("", doc="body group of the grip's spheres (forces, stop conditions)")

    def check(self, path: str) -> None:
        if any(h <= lo for lo, h in zip(self.lo, self.hi)):
            raise SceneError(f"{path}.hi must be above {path}.lo along every axis")


@dataclass(kw_only=True)
class BondSpec:
    """Parallel bonds (Potyondy & Cundall 2004) made at the start between spheres of a material pair."""
    materials: list[str] = spec(doc="the two materials bonded (the same one twice: a bonded body of one material)",
                                length=2)
    gap: float = spec(0.0, doc="spheres whose surfaces are at most this far apart at the start are bonded (those "
                      "that overlap too)", unit="m", ge=0)
    radius_fraction: float = spec(1.0, doc="the bond's radius as a fraction of the smaller sphere's radius",
                                  gt=0, le=1)
    normal_stiffness: float = spec(doc="normal stiffness per unit area of the bond", unit="Pa/m", gt=0)
    shear_stiffness: float = spec(doc="shear stiffness per unit area of the bond", unit="Pa/m", gt=0)
    tensile_strength: float = spec(doc="the bond breaks where -F_n/A + |M_b| R/I reaches it", unit="Pa", gt=0)
    shear_strength: float = spec(doc="the bond breaks where |F_s|/A + |M_t| R/J reaches it", unit="Pa", gt=0)
    to: Literal["spheres", "walls", "meshes"] = spec(
        "spheres", doc="what the bonds join: pairs of spheres, or spheres to the walls (planes) or to the facets "
        "(meshes, the FE body's facets: dem.facet_material) of the other material, a bonded body glued to a mount "
        "or a tool (the sphere's material first; on a mesh each sphere to its nearest facet within the gap)")


@dataclass(kw_only=True)
class LoadSpec:
    """A force spread in equal shares over the free spheres and the polyhedra of a box: a tip load on a bonded
    body, a load on a rock."""
    lo: list[float] = spec(doc="lower corner of the box the loaded particles have their centres in at the start "
                           "(free spheres and polyhedra, by their centroid; with dem.bonds, the spheres of the bonded "
                           "body with the most spheres there: a loose grain is no part of it)", unit="m", length=3)
    hi: list[float] = spec(doc="upper corner of that box", unit="m", length=3)
    force: list[float] = spec(doc="the total force on them", unit="N", length=3)
    ramp: float = spec(0.0, doc="the force grows linearly from zero over this time, then holds (0: at once; a "
                       "quasi-static load is ramped over some periods of the body's slowest mode)", unit="s", ge=0)

    def check(self, path: str) -> None:
        if any(h <= lo for lo, h in zip(self.lo, self.hi)):
            raise SceneError(f"{path}.hi must be above {path}.lo along every axis")


@dataclass(kw_only=True)
class DemSpec:
    dt: Optional[float] = spec(None, doc="time step; left out: automatic from the critical step", unit="s", gt=0)
    dt_safety: float = spec(0.2, doc="automatic time step = dt_safety x critical step", gt=0, le=1)
    allow_unstable_dt: bool = spec(False, doc="accept a dt above the critical step (with a warning)")
    max_initial_overlap: float = spec(0.05, doc="largest overlap of two placed spheres, or of a sphere and a "
                                      "wall, at the start: a fraction of the smaller radius", ge=0)
    gravity: list[float] = spec(doc="gravitational acceleration", unit="m/s^2", length=3,
                                factory=lambda: [0.0, 0.0, -9.81])
    rotation: bool = spec(True, doc="integrate the particles' rotation (false: they only translate; torques "
                          "from friction and rolling resistance are then without effect)")
    cundall_damping: float = spec(0.0, doc="Cundall non-viscous damping coefficient (0: off)", ge=0, lt=1)
    threads: Optional[int] = spec(None, doc="threads of the DEM's parallel kernels (below 2000 spheres it runs "
                                  "serial kernels on one); left out: the machine's physical cores, shared among "
                                  "a study's --jobs; `--threads` overrides it", ge=1)
    skin: Optional[float] = spec(None, doc="Verlet skin of the neighbour lists; left out: 0.2 x smallest "
                                 "radius", unit="m", gt=0)
    facet_depth: Optional[float] = spec(None, doc="depth behind each facet in which a particle is still "
                                        "pushed out; left out: the largest particle diameter", unit="m", gt=0)
    facet_material: str = spec(DEFAULT_MATERIAL, doc="material of the FE body's facets")
    facet_mesh: Optional[FacetMeshSpec] = spec(None, doc="the FE body's facets from a surface mesh file "
                                               "(non-matching meshes: its vertices are projected onto the FE "
                                               "surface, coupling.mapping 'vertex' or 'footprint'); left out: "
                                               "the FE coupling surface's own triangles, a 6-node (P2) face as "
                                               "its 4 sub-triangles through the mid-nodes")
    materials: list[MaterialSpec] = spec(doc="materials; 'default' exists unless listed", factory=list)
    contact: ContactSpec = spec(doc="contact law of every material pair not listed in contact_pairs")
    contact_pairs: list[ContactSpec] = spec(doc="contact laws of particular material pairs", factory=list)
    spheres: list[SphereSpec] = spec(doc="explicitly placed spheres", factory=list)
    sphere_files: list[SphereFileSpec] = spec(doc="spheres read from files (a large bed: a table, not a TOML "
                                              "table a sphere)", factory=list)
    polyhedra: list[PolyhedronSpec] = spec(doc="convex polyhedral particles (a law of polyhedra: volumetric)",
                                           factory=list)
    generate: list[GenerateSpec] = spec(doc="spheres generated in regions (fill or inflow)", factory=list)
    pack: list[PackSpec] = spec(doc="dense random packings of regions (a bonded specimen's spheres)", factory=list)
    grips: list[GripSpec] = spec(doc="boxes whose spheres are held and moved at a constant velocity whatever the "
                                 "forces (kinematic)", factory=list)
    walls: list[WallSpec] = spec(doc="infinite rigid planes", factory=list)
    meshes: list[MeshSpec] = spec(doc="rigid facet surfaces from mesh files", factory=list)
    stop: StopSpec = spec(doc="stop conditions besides the end time", factory=StopSpec)
    guard: GuardSpec = spec(doc="the stability guard (dem.guard.enabled = true)", factory=GuardSpec)
    wear: Optional[WearSpec] = spec(None, doc="Archard's wear of the facets (the FE body's and the meshes'); "
                                    "left out: none, and no wear arrays")
    bonds: list[BondSpec] = spec(doc="parallel bonds between spheres, made at the start; a broken bond leaves "
                                 "the pair its ordinary contact and never forms again (left out: no bonds, and no "
                                 "bond arrays)", factory=list)
    loads: list[LoadSpec] = spec(doc="forces on the particles of boxes (history.csv: each load's force and its "
                                 "particles' mean displacement)", factory=list)

    def wear_hardness_missing(self, materials: list[tuple[str, str]]) -> None:
        """With wear on, each (key, material) of a facet needs the material's hardness."""
        if self.wear is None:
            return
        listed = [m.name for m in self.materials]
        for key, name in materials:
            if self.material(name).hardness is None:
                where = (f"dem.materials[{listed.index(name)}].hardness" if name in listed
                         else f"dem.materials: an entry '{name}' with a hardness")
                raise SceneError(f"{where} is needed by dem.wear ({key} = '{name}')")

    def law_for(self, a: str, b: str) -> ContactSpec:
        """The contact law of a material pair: its own entry in contact_pairs, else the scene's contact."""
        for pair in self.contact_pairs:
            if sorted(pair.materials) == sorted([a, b]):
                return pair
        return self.contact

    @property
    def has_spheres(self) -> bool:
        """Whether the scene has spheres at any time (placed, read, generated, packed)."""
        return bool(self.spheres or self.sphere_files or self.generate or self.pack)

    def material(self, name: str) -> MaterialSpec:
        for m in self.materials:
            if m.name == name:
                return m
        return MaterialSpec(name=DEFAULT_MATERIAL)

    def material_names(self) -> list[str]:
        names = [m.name for m in self.materials]
        return names if DEFAULT_MATERIAL in names else [DEFAULT_MATERIAL] + names

    def check(self, path: str) -> None:
        if not self.has_spheres and not self.polyhedra:
            raise SceneError(f"{path}.spheres must name at least one particle (or use {path}.sphere_files, "
                             f"{path}.generate or {path}.polyhedra)")
        names = self.material_names()
        used = [(f"{path}.spheres[{i}].material", s.material) for i, s in enumerate(self.spheres)]
        used += [(f"{path}.sphere_files[{i}].material", f.material) for i, f in enumerate(self.sphere_files)]
        used += [(f"{path}.polyhedra[{i}].material", p.material) for i, p in enumerate(self.polyhedra)]
        used += [(f"{path}.walls[{i}].material", w.material) for i, w in enumerate(self.walls)]
        used += [(f"{path}.meshes[{i}].material", m.material) for i, m in enumerate(self.meshes)]
        used += [(f"{path}.generate[{i}].material", g.material) for i, g in enumerate(self.generate)]
        used += [(f"{path}.pack[{i}].material", g.material) for i, g in enumerate(self.pack)]
        used += [(f"{path}.contact_pairs[{i}].materials", m) for i, c in enumerate(self.contact_pairs)
                 for m in c.materials]
        used += [(f"{path}.bonds[{i}].materials", m) for i, b in enumerate(self.bonds) for m in b.materials]
        used.append((f"{path}.facet_material", self.facet_material))
        for key, name in used:
            if name not in names:
                raise SceneError(f"{key} = '{name}' is not a material (known: {', '.join(names)})")
        for i, s in enumerate(self.spheres):
            if not self.rotation and any(s.angular_velocity):
                raise SceneError(f"{path}.spheres[{i}].angular_velocity must be zero with {path}.rotation = false")
            if s.density is None and self.material(s.material).density is None:
                raise SceneError(f"{path}.spheres[{i}].density is needed (material '{s.material}' has none)")
        for i, f in enumerate(self.sphere_files):
            if f.density is None and self.material(f.material).density is None:
                raise SceneError(f"{path}.sphere_files[{i}].density is needed (material '{f.material}' has none)")
        for i, g in enumerate(self.generate):
            if self.material(g.material).density is None:
                raise SceneError(f"{path}.generate[{i}]: material '{g.material}' needs a density")
        for i, g in enumerate(self.pack):
            if self.material(g.material).density is None:
                raise SceneError(f"{path}.pack[{i}]: material '{g.material}' needs a density")
        for i, p in enumerate(self.polyhedra):
            if self.material(p.material).density is None:
                raise SceneError(f"{path}.polyhedra[{i}]: material '{p.material}' needs a density")
            if not self.rotation and any(p.angular_velocity):
                raise SceneError(f"{path}.polyhedra[{i}].angular_velocity must be zero with {path}.rotation = false")
        pairs = [(b.to, *b.materials) if b.to != "spheres" else (b.to, *sorted(b.materials)) for b in self.bonds]
        for i, pair in enumerate(pairs):
            if pair in pairs[:i]:
                raise SceneError(f"{path}.bonds[{i}].materials {list(pair[1:])} are bonded twice")
        wall_materials = {w.material for w in self.walls}
        facet_materials = {self.facet_material} | {m.material for m in self.meshes}
        for i, b in enumerate(self.bonds):
            if b.to == "walls" and b.materials[1] not in wall_materials:
                raise SceneError(f"{path}.bonds[{i}].materials[1] = '{b.materials[1]}' is the material of no "
                                 f"{path}.walls entry (to = 'walls' glues spheres to walls)")
            if b.to == "meshes" and b.materials[1] not in facet_materials:
                raise SceneError(f"{path}.bonds[{i}].materials[1] = '{b.materials[1]}' is the material of no facets "
                                 f"({path}.facet_material or a {path}.meshes entry's; to = 'meshes' glues spheres to "
                                 "them)")
        stop = self.stop
        groups = ({s.group for s in self.spheres} | {f.group for f in self.sphere_files} | {w.group for w in self.walls} | {m.group for m in self.meshes}
                  | {p.group for p in self.polyhedra} | {g.group for g in self.grips})
        if stop.force_limit is not None and stop.force_group not in groups:
            raise SceneError(f"{path}.stop.force_group = '{stop.force_group}' is not a group of a body")
        self.wear_hardness_missing([(f"{path}.meshes[{i}].material", m.material) for i, m in enumerate(self.meshes)])
