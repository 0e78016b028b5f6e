"""Contact laws: force from overlap, overlap rate and tangential history, one module per law.

A law module declares its NAME (the scene's `law`), its ID (its rows in the law table), the PARTICLES it acts
on ("spheres" or "polyhedra"), a DOC line, its own scene keys (`Parameters`, a dataclass of `spec` fields),
how it fills its row of the table (`fill`), its critical time step (`critical_dt`) and a line for `cosim check`
(`describe`), and may add `check` for scene rules of its own. Its compiled kernels are made on first use
(`_compiled`, named in KERNELS, `lazy.py`): a law of spheres has `force_and_tangent_stiffness` and
`unit_impact_force` (the dimensionless impact that sets its damping for a restitution).
Registering it is its line in LAWS; the table, the time step, the restitution, the contact kernels, the scene
check and the scene reference all loop over LAWS.

A scene's contact entries are read once (`read`: here, without numba, for the master's check); the law table
(`table.build`) is made from what was read.
"""
from cosim_common.registry import Registry
from cosim_common.scene import SceneError

from . import hertz_mindlin, linear, volumetric

LAWS = Registry("contact law", (linear, hertz_mindlin, volumetric))


def own_parameters(contact, path: str = "dem.contact"):
    """The law's own keys of a contact entry, as its Parameters dataclass (SceneError naming the key); keys of
    the other laws are left alone, so that one scene can try each law in turn."""
    from cosim_common.scene.core import build_choice
    return build_choice(LAWS[contact.law].Parameters, [law.Parameters for law in LAWS], contact.parameters,
                        path)


def read(dem, path: str = "dem") -> list:
    """The own parameters of each contact entry (dem.contact, then each of dem.contact_pairs), read once and in
    that order: the law a registered one, its own keys its Parameters, its own scene rules (`check`) met;
    SceneError naming the key."""
    own = []
    for where, contact in [(f"{path}.contact", dem.contact)] + [(f"{path}.contact_pairs[{i}]", c)
                                                                for i, c in enumerate(dem.contact_pairs)]:
        if contact.law not in LAWS.names():
            raise SceneError(f"{where}.law must be one of {', '.join(repr(n) for n in LAWS.names())}, got "
                             f"'{contact.law}'")
        law = LAWS[contact.law]
        own.append(own_parameters(contact, where))
        if hasattr(law, "check"):
            law.check(dem, contact, own[-1], where)
    return own
