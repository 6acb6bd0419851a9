"""After the test: read a recorded EFT test, evaluate it, diagnose the shakedown and close the
loop (Appendix 3 "Tests with Small Amplitude Sinesweep Input", Sections 6.1.2, 6.5-6.6,
7.1-7.3, Chapter 8).

* :mod:`~eftcli.posttest.recorded` - a recorded test as one :class:`~eftcli.data.Run`:
  channel mapping (volts, polarity, sensor expressions of Eqs. 8.2-8.7), offsets removed as
  the DSP removes them, alignment to the command file, the campaign file (``test/<id>``).
* :mod:`~eftcli.posttest.tracking` - the evaluation: force tracking, response against the
  expected and the simulated one, spool demand, the oscillation left after the command.
* :mod:`~eftcli.posttest.diagnose` - the shakedown diagnosis: P gain, flow curve, delay,
  constant leakage, each sized by fitting the simulator to the test.
* :mod:`~eftcli.posttest.proposal` - the proposed system file and flow table (new files).
* :mod:`~eftcli.posttest.actuator` - the actuator's effect on the structure (Section 7.3).
* :mod:`~eftcli.posttest.compare` - EFT against shake-table test (Chapter 8).
* :mod:`~eftcli.posttest.synth` - synthetic recorded tests with a known truth.
* :mod:`~eftcli.posttest.spectra`, :mod:`~eftcli.posttest.model`,
  :mod:`~eftcli.posttest.expressions` - the measures, the simulations and the channel
  expressions they share.

Submodules are imported on use, so importing this package stays light.
"""
