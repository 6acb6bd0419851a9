"""Identification of the test system from recorded lab runs (Chapter 4, Appendix 3).

* :mod:`eftcli.identify.valve` - servovalve dynamics from a blocked-actuator sinesweep
  (Section 4.2.1, Eq. A3.4): valve gain K_s, natural frequency, damping ratio and delay.
* :mod:`eftcli.identify.flow` - the nonlinear no-load flow curve from displacement-controlled
  runs in air (Section 4.2.5, Table A3.1).
* :mod:`eftcli.identify.structure` - stiffness from a static loading test (Fig. 4.10) and
  viscous damping, Coulomb friction (and mass) from a free vibration (Section 4.4, Eq. 3.38).
* :mod:`eftcli.identify.springs` - the spring model of that fit (linear, precompressed,
  hysteretic) from the system file, the static test's result or command-line values.

Each function takes :class:`eftcli.data.Run` objects (see :func:`eftcli.runs.read_run`)
and returns a frozen result object with ``to_dict()`` for JSON.
"""
