"""Parameters of the test-system model (Chapter 3) taken from the system file, and its
linearization for pole/zero and frequency-response checks (Sections 3.5, 5.1.2).

The model, with the thesis's equation numbers:

* controller ``v = C_F (G_p e + G_d de/dt)``, ``e = u - F`` (Eqs. 3.1-3.2), +/-10 V limits
  (Fig. 3.3); in displacement control the displacement conversion factor replaces C_F;
* inner loop and pilot stage ``tau Q_vp' + Q_vp = K_vp (v - K_3 x~_v)``, ``A_v x~_v' = Q_vp``
  (Eqs. 3.3-3.7, "second-order"), the same without the pilot lag (tau = 0, "first-order",
  time constant T_d = A_v/(K_3 K_vp) of Eq. 4.6), or the valve gain ``x_v = K_s v``
  (Eq. 3.47 with v = C_F G_p e of Eq. 3.46, "gain"); spool opening clipped to [-1, 1];
* flow ``Q_L = Q(x_v) sqrt(1 - sign(x_v) P_L/P_s)`` (Eq. 3.24) with ``Q(x_v) = K_v x_v`` or a
  piecewise-linear flow curve (Section 4.2.5);
* actuator ``Q_L = K_a P_L' + C_l P_L + A x' + Q_c`` (Eq. 3.37 plus the constant leakage Q_c of
  Section 7.1.1);
* structure ``A P_L - F_c = m x'' + c x' + f_s(x)`` (Eq. 3.38) with sticking Coulomb friction
  (Fig. 3.8) and a linear, precompressed (Section 4.4) or bilinear hysteretic (Chapter 8) spring.

Units: kip, in, s, ksi, in^3/s; mass kip*s^2/in; spool opening as a fraction of x_vmax.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import OptionError

VALVE_MODELS = ("second-order", "first-order", "gain")
CONTROL_MODES = ("force", "displacement", "valve", "free")
LOADS = ("structure", "air", "blocked")
SPRINGS = ("linear", "precompressed", "hysteretic")


# Index of each parameter in the packed array handed to the compiled kernel.
PARAM_NAMES = (
    "mass",
    "damping",
    "stiffness",
    "friction",
    "spring",
    "stiffness_2",
    "break_displacement",
    "area",
    "compressibility",
    "leakage",
    "constant_leakage",
    "supply_pressure",
    "valve_model",
    "pilot_time_constant",
    "pilot_flow_gain",
    "spool_area",
    "lvdt_gain",
    "max_stroke",
    "valve_gain",
    "p_gain",
    "d_gain",
    "conversion",
    "control",
    "load",
)
P = {name: i for i, name in enumerate(PARAM_NAMES)}


@dataclass(frozen=True)
class PlantParams:
    """The physical test system as simulated (plant side, not the compensator).

    Attributes
    ----------
    mass : float
        Structural mass m, kip*s^2/in (Eq. 3.38).
    damping : float
        Viscous damping c, kip*s/in.
    stiffness : float
        Initial stiffness k, kip/in.
    friction : float
        Coulomb friction F_c, kip.
    spring : str
        ``"linear"``, ``"precompressed"`` or ``"hysteretic"``.
    stiffness_2 : float
        Stiffness beyond the precompression or after yield, kip/in (equals ``stiffness``
        for a linear spring).
    break_displacement : float
        Precompression or yield displacement, in (infinite for a linear spring).
    area : float
        Piston area A, in^2.
    compressibility : float
        K_a = V_t/(4 beta_e), in^3/ksi (Eq. 3.37).
    leakage : float
        Proportional leakage C_l, in^3/s/ksi.
    constant_leakage : float
        Constant leakage Q_c, in^3/s (Section 7.1.1).
    supply_pressure : float
        P_s, ksi (Eq. 3.24).
    flow_gain : float
        Initial no-load flow gain of the plant's flow curve, in^3/s.
    flow_spool, flow_flow : tuple of float
        The plant's no-load flow curve Q(x_v): spool openings (fraction) and flows (in^3/s).
    valve_model : str
        ``"second-order"`` (Eq. 3.7), ``"first-order"`` or ``"gain"`` (Eq. 3.47).
    pilot_time_constant, pilot_flow_gain, spool_area, lvdt_gain, max_stroke : float
        tau (s), K_vp (in^3/s/V), A_v (in^2), K_3 (V/in), x_vmax (in) of Eqs. 3.3-3.7.
    valve_gain : float
        K_s, 1/V (Eq. 3.47), used by the ``"gain"`` valve model.
    p_gain, d_gain : float
        Controller gains G_p (-) and G_d (s), Eq. 3.1.
    conversion : float
        C_F (V/kip) in force control, the displacement conversion factor (V/in) in
        displacement control, 1 for the open-loop valve test.
    control : str
        ``"force"``, ``"displacement"``, ``"valve"`` (valve command given directly, V) or
        ``"free"`` (actuator detached: free vibration of the structure, Section 4.4).
    load : str
        ``"structure"`` (Eq. 3.38), ``"air"`` (actuator unloaded, P_L = 0) or ``"blocked"``.
    """

    mass: float
    damping: float
    stiffness: float
    friction: float
    spring: str
    stiffness_2: float
    break_displacement: float
    area: float
    compressibility: float
    leakage: float
    constant_leakage: float
    supply_pressure: float
    flow_gain: float
    flow_spool: tuple[float, ...]
    flow_flow: tuple[float, ...]
    valve_model: str
    pilot_time_constant: float
    pilot_flow_gain: float
    spool_area: float
    lvdt_gain: float
    max_stroke: float
    valve_gain: float
    p_gain: float
    d_gain: float
    conversion: float
    control: str
    load: str

    @classmethod
    def from_config(
        cls,
        cfg,
        flow=None,
        *,
        valve_model: str = "second-order",
        control: str = "force",
        load: str = "structure",
        p_gain: float | None = None,
        d_gain: float | None = None,
    ) -> PlantParams:
        """Collect the plant parameters a simulation needs from a :class:`SystemConfig`.

        Parameters
        ----------
        cfg : eftcli.config.SystemConfig
            The system file.
        flow : eftcli.flowtable.FlowCurve or None
            The plant's no-load flow curve; ``None`` means the linear ``K_v x_v`` (Eq. 3.45).
        valve_model, control, load : str
            See the class attributes.
        p_gain, d_gain : float or None
            Override the controller gains of the system file (-, s).

        Raises
        ------
        MissingKeyError
            Naming the first key the chosen model needs that the file lacks.
        OptionError
            For an unknown model, control mode or load.
        """
        from ..flowtable import FlowCurve

        for value, allowed, what in (
            (valve_model, VALVE_MODELS, "valve model"),
            (control, CONTROL_MODES, "control mode"),
            (load, LOADS, "load"),
        ):
            if value not in allowed:
                raise OptionError(f"unknown {what} {value!r}; choose one of {', '.join(allowed)}")
        purpose = f"simulation ({control} control, {valve_model} valve, {load})"
        # a negative P gain is positive feedback, a negative D gain an anti-lead (Eq. 3.1)
        if p_gain is not None and not (np.isfinite(p_gain) and p_gain > 0):
            raise OptionError(f"P gain G_p (--p-gain) must be positive, got {p_gain!r}")
        if d_gain is not None and not (np.isfinite(d_gain) and d_gain >= 0):
            raise OptionError(f"D gain G_d (--d-gain) must be zero or positive, got {d_gain!r} s")

        def req(key: str) -> float:
            return cfg.require(key, purpose)

        structure = load == "structure"
        mass = req("structure.mass") if structure else 0.0
        stiffness = req("structure.stiffness") if structure else 0.0
        damping = req("structure.damping") if structure else 0.0
        friction = req("structure.friction") if structure else 0.0
        spring = cfg.spring if structure else "linear"
        k2, brk = stiffness, float("inf")
        if spring == "precompressed":
            k2, brk = req("structure.stiffness_2"), req("structure.precompression")
        elif spring == "hysteretic":
            k2, brk = req("structure.stiffness_2"), req("structure.yield_displacement")
        hydraulic = load != "blocked" and control != "free"
        area = req("actuator.area") if hydraulic else 1.0
        ka = req("actuator.compressibility") if structure and hydraulic else 0.0
        cl = req("actuator.leakage") if structure and hydraulic else 0.0
        qc = req("actuator.constant_leakage") if hydraulic else 0.0
        ps = req("hydraulics.supply_pressure") if structure and hydraulic else 1.0
        if flow is None:
            kv = req("servovalve.flow_gain") if hydraulic else 1.0
            flow = FlowCurve.linear(kv)
        tau = kvp = av = k3 = xv = 0.0
        if control == "free":
            valve_model = "gain"
        elif valve_model in ("second-order", "first-order"):
            kvp, av = req("servovalve.pilot_flow_gain"), req("servovalve.spool_area")
            k3, xv = req("servovalve.lvdt_gain"), req("servovalve.max_stroke")
            if valve_model == "second-order":
                tau = req("servovalve.pilot_time_constant")
        ks = 0.0
        if control != "free":
            ks = (
                req("servovalve.gain")
                if valve_model == "gain"
                else cfg.optional("servovalve.gain") or 0.0
            )
        if control == "free":
            gp, gd, conv = 0.0, 0.0, 0.0
        elif control == "valve":
            gp, gd, conv = 1.0, 0.0, 1.0  # P gain unity, D gain zero (Section 4.2.1)
        else:
            gp = req("controller.p_gain") if p_gain is None else float(p_gain)
            gd = req("controller.d_gain") if d_gain is None else float(d_gain)
            conv = req(
                "controller.force_conversion"
                if control == "force"
                else "controller.displacement_conversion"
            )
        if valve_model == "gain":
            gd = 0.0  # Eq. 3.46: the low-frequency model drops the D gain
        if control in ("force", "free") and load != "structure":
            raise OptionError("force control needs the structure attached (load='structure')")
        return cls(
            mass=mass,
            damping=damping,
            stiffness=stiffness,
            friction=friction,
            spring=spring,
            stiffness_2=k2,
            break_displacement=brk,
            area=area,
            compressibility=ka,
            leakage=cl,
            constant_leakage=qc,
            supply_pressure=ps,
            flow_gain=float(flow.initial_gain()),
            flow_spool=tuple(float(s) for s in flow.spool),
            flow_flow=tuple(float(q) for q in flow.flow),
            valve_model=valve_model,
            pilot_time_constant=tau,
            pilot_flow_gain=kvp,
            spool_area=av,
            lvdt_gain=k3,
            max_stroke=xv,
            valve_gain=ks,
            p_gain=gp,
            d_gain=gd,
            conversion=conv,
            control=control,
            load=load,
        )

    def packed(self) -> np.ndarray:
        """The parameters as a float array in the order of :data:`PARAM_NAMES` (for the kernel)."""
        codes = {
            "spring": SPRINGS.index(self.spring),
            "valve_model": VALVE_MODELS.index(self.valve_model),
            "control": CONTROL_MODES.index(self.control),
            "load": LOADS.index(self.load),
        }
        d = asdict(self)
        return np.array([float(codes.get(n, d.get(n, 0.0))) for n in PARAM_NAMES], dtype=float)

    def to_dict(self) -> dict:
        """JSON-serialisable parameters (a linear spring's infinite ``break_displacement`` is
        written as the string ``"none"``)."""
        d = asdict(self)
        d["flow_spool"], d["flow_flow"] = list(self.flow_spool), list(self.flow_flow)
        if not np.isfinite(self.break_displacement):
            d["break_displacement"] = "none"
        return d


def linear_state_space(plant: PlantParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State-space form of the model linearized at the null point (Sections 3.4-3.5, 5.1.2).

    Linearization: Q_L = K_v x_v (Eq. 3.45), initial stiffness, no friction, no limits.
    Input the force command u (kip), output the force F = A P_L (kip).  With the
    ``"second-order"`` valve and G_d = 0 its transfer function is Eq. (5.1); with ``"gain"``
    Eq. (3.48).  The D gain acting on the command's derivative is absorbed in the last state
    (``z = tau Q_vp - K_vp C_F G_d u`` for the second-order valve, ``w = x_v - beta u`` for the
    first-order one), so the system stays proper.

    Returns
    -------
    A, B, C, D : numpy.ndarray
        ``s' = A s + B u``, ``F = C s + D u`` with states ``[x, x', P_L, last]``
        (``[x, x', P_L, x_v, z]`` for the second-order valve).
    """
    if plant.control != "force" or plant.load != "structure":
        raise OptionError("the linearized model is defined for force control of the structure")
    m, c, k = plant.mass, plant.damping, plant.stiffness
    a, ka, cl, kv = plant.area, plant.compressibility, plant.leakage, plant.flow_gain
    cf, gp, gd = plant.conversion, plant.p_gain, plant.d_gain
    model = plant.valve_model
    n = {"gain": 3, "first-order": 4, "second-order": 5}[model]

    def lin(coeffs: dict[int, float], u: float = 0.0) -> tuple[np.ndarray, float]:
        row = np.zeros(n)
        for i, v in coeffs.items():
            row[i] = v
        return row, u

    def add(*terms: tuple[float, tuple[np.ndarray, float]]) -> tuple[np.ndarray, float]:
        row, u = np.zeros(n), 0.0
        for w, (r, b) in terms:
            row, u = row + w * r, u + w * b
        return row, u

    x_dot = lin({1: 1.0})
    p_l = lin({2: 1.0})
    if model == "gain":
        spool = add(
            (cf * gp * plant.valve_gain, lin({}, 1.0)), (-cf * gp * plant.valve_gain * a, p_l)
        )
    elif model == "first-order":
        beta = plant.pilot_flow_gain * cf * gd / (plant.spool_area * plant.max_stroke)
        spool = lin({3: 1.0}, beta)
    else:
        spool = lin({3: 1.0})
    # Eq. 3.37: K_a P_L' = K_v x_v - C_l P_L - A x'
    p_dot = add((kv / ka, spool), (-cl / ka, p_l), (-a / ka, x_dot))
    # Eq. 3.38: m x'' = A P_L - c x' - k x
    x_ddot = add((a / m, p_l), (-c / m, x_dot), (-k / m, lin({0: 1.0})))
    rows = [x_dot, x_ddot, p_dot]
    if model != "gain":
        kvp, av, k3, xv = plant.pilot_flow_gain, plant.spool_area, plant.lvdt_gain, plant.max_stroke
        # Eq. 3.1 without the command-derivative term: C_F G_p (u - A P_L) - C_F G_d A P_L'
        v = add((cf * gp, lin({}, 1.0)), (-cf * gp * a, p_l), (-cf * gd * a, p_dot))
        inner = add((1.0, v), (-k3 * xv, spool))  # Eq. 3.3: v - K_3 x~_v
        if model == "first-order":
            rows.append(add((kvp / (av * xv), inner)))  # w' (Eqs. 3.6-3.7 with tau = 0)
        else:
            tau = plant.pilot_time_constant
            q_vp = lin({4: 1.0 / tau}, kvp * cf * gd / tau)  # Q_vp = (z + K_vp C_F G_d u)/tau
            rows.append(add((1.0 / (av * xv), q_vp)))  # Eq. 3.6
            rows.append(add((kvp, inner), (-1.0, q_vp)))  # z' from Eq. 3.4
    amat = np.array([r for r, _ in rows])
    bmat = np.array([[b] for _, b in rows])
    cmat = np.zeros((1, n))
    cmat[0, 2] = a
    return amat, bmat, cmat, np.zeros((1, 1))


def fastest_rate(plant: PlantParams) -> float:
    """Largest eigenvalue magnitude of the linearized model, 1/s (sets the integration step)."""
    if plant.control == "force" and plant.load == "structure":
        amat = linear_state_space(plant)[0]
        rates = [float(np.max(np.abs(np.linalg.eigvals(amat))))]
    else:
        rates = [1.0]
    if plant.valve_model != "gain":
        # open-loop inner loop (Eq. 3.7): tau A_v s^2 + A_v s + K_3 K_vp = 0
        kvp, av, k3 = plant.pilot_flow_gain, plant.spool_area, plant.lvdt_gain
        if plant.valve_model == "second-order":
            roots = np.roots([plant.pilot_time_constant * av, av, k3 * kvp])
        else:
            roots = np.array([k3 * kvp / av])
        rates.append(float(np.max(np.abs(roots))))
    if plant.load == "structure":
        rates.append(float(np.sqrt(plant.stiffness / plant.mass)) + plant.damping / plant.mass)
        if plant.compressibility > 0:
            # oil-column mode A^2/K_a against the mass, and the leakage pole C_l/K_a
            rates.append(float(np.sqrt(plant.area**2 / (plant.compressibility * plant.mass))))
            rates.append(plant.leakage / plant.compressibility)
    return max(rates)
