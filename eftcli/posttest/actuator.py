"""The actuator's effect on the structure (Section 7.3): a free vibration with the actuator
attached under zero force command.

* The load-cell force regressed on the structural velocity (Fig. 7.16),
  ``-F = c_a x' + f_a sign(x')``: the actuator's equivalent viscous damping ``c_a`` (the
  slope, kip*s/in) and friction ``f_a`` (the intercept, kip).
* Eq. (3.38) fitted twice (:func:`eftcli.identify.structure.identify_damping`): without an
  input force, which gives the damping and friction of the *system* (structure and
  actuator), and with the measured force as the input F, which gives those of the
  *structure* alone.  Section 7.3.1: structure + actuator = system, for the damping and
  for the friction (:func:`damping_identity`).
* The compensation read from the sign of the actuator's damping (Section 7.3.2): a
  negative ``c_a`` puts energy in (over-compensation: the structure looks less damped), a
  positive one takes it out (under-compensation: more damped).  Within
  :data:`COMPENSATED_BAND` of the structure's own damping the loop counts as compensated.
  The thesis's correctly compensated test still showed ``c_a = -0.022`` with a positive
  friction of 38 lb (the actuator cancelling its own seal friction, Section 7.3.1), so in
  a lab compare with a test of known compensation, not only with zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..data import Run
from ..errors import OptionError
from ..results import Result, quantity

#: |c_a| below this fraction of the structure's damping counts as compensated, -.
COMPENSATED_BAND = 0.1
#: The identity structure + actuator = system holds when each closure is within this
#: fraction of the largest of its three terms (the thesis's own numbers close within 7 %
#: for the damping and 12-16 % for the friction, Sections 7.3.1-7.3.2).
IDENTITY_TOLERANCE = 0.2
#: Samples with |x'| below this fraction of its peak are left out of the regression (the
#: sign of the friction is undefined at rest), -.
MIN_VELOCITY = 0.02


@dataclass(frozen=True)
class DampingIdentity(Result):
    """Section 7.3.1: the structure's damping (friction) plus the actuator's gives the
    system's."""

    system_damping: float = quantity(
        "kip*s/in", "Section 7.3.1", "c of the free-vibration fit, F = 0"
    )
    structure_damping: float = quantity(
        "kip*s/in", "Section 7.3.1", "c with the measured F as input"
    )
    actuator_damping: float = quantity("kip*s/in", "Fig. 7.16", "slope of -F against x'")
    damping_closure: float = quantity("kip*s/in", "", "system - (structure + actuator)")
    system_friction: float = quantity("kip", "Section 7.3.1", "F_c of the fit, F = 0")
    structure_friction: float = quantity("kip", "Section 7.3.1", "F_c with the measured F as input")
    actuator_friction: float = quantity("kip", "Fig. 7.16", "intercept of -F against x'")
    friction_closure: float = quantity("kip", "", "system - (structure + actuator)")
    holds: bool = quantity(
        "", "", f"each closure within {IDENTITY_TOLERANCE:.0%} of its largest term"
    )


def damping_identity(
    system: tuple[float, float],
    structure: tuple[float, float],
    actuator: tuple[float, float],
    velocity_rms: float = 0.0,
) -> DampingIdentity:
    """Check structure + actuator = system (Section 7.3.1).

    Parameters
    ----------
    system, structure, actuator : (float, float)
        (viscous damping kip*s/in, friction kip) of each.
    velocity_rms : float
        RMS structural velocity of the test, in/s: the friction closure is also measured
        against the viscous force c x' in play (a friction of a few lb is hard to tell
        from a little viscous damping when the damping forces are tens of lb).
    """
    dc = system[0] - (structure[0] + actuator[0])
    df = system[1] - (structure[1] + actuator[1])
    big_c = max(abs(system[0]), abs(structure[0]), abs(actuator[0]))
    big_f = max(abs(system[1]), abs(structure[1]), abs(actuator[1]), big_c * velocity_rms)
    holds = (
        abs(dc) <= IDENTITY_TOLERANCE * big_c + 1e-12
        and abs(df) <= IDENTITY_TOLERANCE * big_f + 1e-12
    )
    return DampingIdentity(
        system_damping=system[0],
        structure_damping=structure[0],
        actuator_damping=actuator[0],
        damping_closure=dc,
        system_friction=system[1],
        structure_friction=structure[1],
        actuator_friction=actuator[1],
        friction_closure=df,
        holds=bool(holds),
    )


@dataclass(frozen=True)
class ActuatorSeries:
    """Histories for the figure (not in the JSON)."""

    time: np.ndarray
    measured: np.ndarray
    time_system: np.ndarray
    fitted_system: np.ndarray
    time_structure: np.ndarray
    fitted_structure: np.ndarray
    velocity: np.ndarray
    force: np.ndarray


@dataclass(frozen=True)
class ActuatorEffect(Result):
    """``eft actuator-effect``: the actuator's damping and friction and what they mean."""

    actuator_damping: float = quantity(
        "kip*s/in", "Fig. 7.16", "slope of the resisting force -F against x'"
    )
    actuator_damping_ci: tuple[float, float] = quantity("kip*s/in", "", "95% interval")
    actuator_friction: float = quantity("kip", "Fig. 7.16", "intercept (friction) of -F against x'")
    actuator_friction_ci: tuple[float, float] = quantity("kip", "", "95% interval")
    r_squared: float = quantity("-", "", "of the regression")
    samples: int = quantity("", "", "samples in the regression")
    identity: DampingIdentity | None = quantity(
        "", "Section 7.3.1", "structure + actuator = system", default=None
    )
    system_damping_ratio: float = quantity(
        "-", "Section 7.3.1", "zeta of the system fit", default=math.nan
    )
    structure_damping_ratio: float = quantity(
        "-", "Section 7.3.1", "zeta of the structure fit", default=math.nan
    )
    compensation: str = quantity(
        "", "Section 7.3.2", "over-compensated, under-compensated or compensated", default=""
    )
    response: str = quantity(
        "", "", "response fitted (displacement or velocity)", default="displacement"
    )
    series: ActuatorSeries | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready result (the histories left out)."""
        d = Result.to_dict(replace(self, series=None))
        d.pop("series", None)
        return d


def regress_force(
    velocity: np.ndarray, force: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Least squares of ``-F = c_a x' + f_a sign(x')`` (Fig. 7.16).

    Returns
    -------
    (coefficients, half_widths, r_squared, samples)
        ``[c_a, f_a]`` (kip*s/in, kip), their 95 % half-widths, R^2 and the samples used.
    """
    v = np.asarray(velocity, dtype=float)
    y = -np.asarray(force, dtype=float)
    keep = np.abs(v) > MIN_VELOCITY * float(np.max(np.abs(v)))
    v, y = v[keep], y[keep]
    if v.size < 10:
        raise OptionError(
            f"the regression needs a moving structure: {v.size} samples with velocity"
        )
    a = np.column_stack([v, np.sign(v)])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    r = y - a @ coef
    dof = max(v.size - 2, 1)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.inv(a.T @ a)
    half = 1.96 * np.sqrt(np.diag(cov))
    ss = float(np.sum((y - y.mean()) ** 2))
    return coef, half, 1.0 - float(r @ r) / ss if ss > 0 else math.nan, int(v.size)


def actuator_effect(
    run: Run,
    cfg,
    *,
    response: str = "displacement",
    fit_mass: bool = False,
    velocity: str = "velocity",
    displacement: str = "displacement",
    force: str = "force",
) -> ActuatorEffect:
    """Analyse a free vibration with the actuator attached (Section 7.3, see the module).

    Parameters
    ----------
    run : Run
        From release: the ``velocity`` (in/s), ``force`` (kip) and ``displacement`` (in)
        channels.
    cfg : SystemConfig
        Mass and spring of the structure (``[structure]``).
    response : {"displacement", "velocity"}
        The response the two fits of Eq. (3.38) compare.
    fit_mass : bool
        Also fit the mass (Section 8.2).
    """
    from ..identify.springs import spring_model
    from ..identify.structure import identify_damping

    src = run.provenance.source
    for name in (velocity, force, response if response != "velocity" else velocity):
        if name not in run.channels:
            raise OptionError(f"{src}: no channel {name!r}; channels: {', '.join(run.channels)}")
    mass = cfg.require("structure.mass", "the actuator's effect (Section 7.3)")
    spring = spring_model(cfg)
    kw = dict(
        mass=mass,
        spring=spring,
        response=response,
        velocity=velocity,
        displacement=displacement,
        fit_mass=fit_mass,
    )
    system = identify_damping(run, **kw)
    structure = identify_damping(run, force=force, **kw)
    v = np.asarray(run.channels[velocity], dtype=float)
    f = np.asarray(run.channels[force], dtype=float)
    n = min(system.time.size, v.size)  # the fit's motion (free vibration until it stops)
    coef, half, r2, used = regress_force(v[:n], f[:n])
    c_a, f_a = float(coef[0]), float(coef[1])
    ident = damping_identity(
        (system.damping_coefficient, system.friction),
        (structure.damping_coefficient, structure.friction),
        (c_a, f_a),
        velocity_rms=float(np.sqrt(np.mean(v[:n] ** 2))),
    )
    band = COMPENSATED_BAND * abs(structure.damping_coefficient)
    state = (
        "compensated"
        if abs(c_a) <= band
        else ("over-compensated" if c_a < 0 else "under-compensated")
    )
    series = ActuatorSeries(
        time=run.times(),
        measured=np.asarray(run.channels[response if response == "velocity" else displacement]),
        time_system=system.time,
        fitted_system=system.fitted,
        time_structure=structure.time,
        fitted_structure=structure.fitted,
        velocity=v[:n],
        force=f[:n],
    )
    return ActuatorEffect(
        actuator_damping=c_a,
        actuator_damping_ci=(c_a - float(half[0]), c_a + float(half[0])),
        actuator_friction=f_a,
        actuator_friction_ci=(f_a - float(half[1]), f_a + float(half[1])),
        r_squared=r2,
        samples=used,
        identity=ident,
        system_damping_ratio=system.damping_ratio,
        structure_damping_ratio=structure.damping_ratio,
        compensation=state,
        response=response,
        series=series,
    )


__all__ = [
    "ActuatorEffect",
    "COMPENSATED_BAND",
    "DampingIdentity",
    "IDENTITY_TOLERANCE",
    "actuator_effect",
    "damping_identity",
    "regress_force",
]
