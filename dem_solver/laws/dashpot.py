"""The rule by which a law's dashpot meets the leapfrog (`integrator.py`), so that the restitution measured at
the automatic step is the one asked for (`restitution.py` solves the damping for the continuous law).

A contact force is sampled once a step, at the positions of that step, and stands for the whole step. Two
things about the dashpot then go wrong by an amount of the order of the step (measured on a sphere dropped on
a wall at the default step, 8 to 22 steps a contact: e = 0.1 came out 0.070-0.105 over the arrival phases):

- the velocity of that step is the half-step one, half a step old: the dashpot over-damps. Taking instead the
  velocity half a step on under the contact's own dashpot (implicitly) under-damps by as much, to first order
  in the step, for both laws (e = 0.1 with the rest of this rule: linear -12.7 % and +12.7 %, Hertz -8.8 %
  and +9.1 %); their mean, the velocity a quarter step on, cancels it (`velocity`);
- the dashpot force jumps from zero as the contact starts (linear) or rises steeply (Hertz), so which part
  of that first impulse a step catches depends on where in the step the contact began: the step in which it
  begins carries the dashpot from the contact's start on (`starts_this_step`; the start is where the
  half-step velocity, constant since the last step, brought the overlap from zero).

The linear law also averages its force over the step, its clamp included (the force is linear in time over
a step), which removes the phase of the contact's end; the Hertz law's end is smooth enough as it is.
"""
from numba import njit


@njit(inline="always", no_cpython_wrapper=True)
def velocity(overlap_rate, damping, effective_mass, dt):
    """The overlap rate the dashpot is evaluated with: the half-step one taken a quarter step on under the
    contact's own dashpot of coefficient `damping` (N s/m), implicitly (so the damping cannot overshoot)."""
    return overlap_rate / (1.0 + 0.25 * damping * dt / effective_mass)


@njit(inline="always", no_cpython_wrapper=True)
def starts_this_step(overlap, overlap_rate, dt):
    """Whether the contact began since the last step (that step's overlap, overlap - rate dt, was none).
    An overlap of a millionth of the step's travel counts as none: a body that arrives on a step's boundary
    had, within rounding, no overlap there, and its contact (a polyhedron's is measured with a tolerance)
    no force."""
    return overlap <= overlap_rate * dt * (1.0 + 1e-6)
