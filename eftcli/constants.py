"""Physical constants and unit conversion factors used throughout eftcli.

The project works in the thesis's unit system: kip, in, s, ksi, in^3/s, mass in
kip*s^2/in.  Every conversion to or from another unit happens at an I/O boundary
through one of these named factors.
"""

G = 386.1  # in/s^2, standard gravity in the thesis's units (m = W / g)
GPM = 231.0 / 60.0  # in^3/s per US gallon per minute (231 in^3 per gallon)
IN_PER_M = 1.0 / 0.0254  # in per m (exact inch definition)
IN_PER_CM = IN_PER_M / 100.0  # in per cm
IN_PER_FT = 12.0  # in per ft

COMMAND_DT = 0.002  # s, default command-file time step (Section 6.1.2)
