"""Write sample_data/synthetic_record.at2: the ground-motion record shipped for the demo.

It is a record of our own making (see eftcli.records.synthetic): Kanai-Tajimi filtered
white noise (f_g = 2.5 Hz, zeta_g = 0.6) under a build-up / plateau / decay envelope,
30 s at 0.01 s, scaled to a 0.3 g peak, written as a legacy-style PEER AT2 file in
units of g.  Run:  .venv/bin/python sample_data/make_synthetic_record.py [--force]
"""

from __future__ import annotations

import sys
from pathlib import Path

from eftcli.records.at2 import write_at2
from eftcli.records.synthetic import synthetic_record


def main() -> None:
    out = Path(__file__).with_name("synthetic_record.at2")
    rec = synthetic_record(duration=30.0, dt=0.01, pga=0.3, seed=2026)
    write_at2(
        str(out),
        rec,
        (
            "SYNTHETIC STRONG MOTION RECORD. MADE BY eftcli (eftcli.records.synthetic), SEED 2026.",
            "KANAI-TAJIMI FILTERED NOISE f_g=2.5 Hz zeta_g=0.6, ENVELOPE 2/8 s, DECAY 0.25/s, SYN000",
        ),
        overwrite="--force" in sys.argv,
    )
    print(f"wrote {out} ({rec.npts} points at {rec.dt} s, PGA 0.3 g)")


if __name__ == "__main__":
    main()
