"""The flow-table reader (eftcli.flowtable): line ends, BOM, real line numbers, ranges."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import LINE_END_VARIANTS, line_end_variant

from eftcli.errors import FormatError, NonFiniteValueError
from eftcli.flowtable import FlowCurve, check_curve_columns, read_flow_table

TABLE = Path(__file__).resolve().parents[1] / "sample_data" / "sdof-cart" / "table_4_2_flow.csv"


@pytest.mark.parametrize("variant", LINE_END_VARIANTS)
def test_bom_and_any_line_end_give_table_4_2(tmp_path, variant):
    p = tmp_path / "f.csv"
    p.write_bytes(line_end_variant(TABLE.read_bytes(), variant))
    curve = read_flow_table(p)
    np.testing.assert_array_equal(curve.flow, FlowCurve.thesis_table_4_2().flow)


def test_messages_give_the_file_line_and_cut_what_they_quote(tmp_path):
    lines = TABLE.read_text().splitlines()
    first_data = next(i for i, ln in enumerate(lines) if ln[:1] in "-0123456789")
    bad = list(lines)
    bad[first_data + 2] = "x" * 5000 + ",1"
    p = tmp_path / "f.csv"
    p.write_text("\n".join(bad) + "\n")
    with pytest.raises(
        FormatError,
        match=rf"line {first_data + 3}: spool and flow must be numbers, got 'x{{80}}'\.\.\. \(5002 characters\)$",
    ):
        read_flow_table(p)
    bad = list(lines)
    bad[first_data + 2] = bad[first_data + 2].replace(bad[first_data + 2].split(",")[1], "1e9")
    p.write_text("\n".join(bad) + "\n")
    with pytest.raises(FormatError, match=r"flow 1e\+09 in\^3/s is beyond the physical range"):
        read_flow_table(p)
    p.write_text("spool,flow\n" + "".join(f"{s},{s}\n" for s in np.linspace(-1, 1, 2000)))
    with pytest.raises(FormatError, match="more than 1001 points"):
        read_flow_table(p)


def test_the_writer_check_refuses_non_finite_columns():
    check_curve_columns(np.array([-1.0, 0.0, 1.0]), np.array([-5.0, 0.0, 5.0]), "t")
    with pytest.raises(NonFiniteValueError, match="flow column"):
        check_curve_columns(np.array([-1.0, 0.0, 1.0]), np.array([-5.0, np.nan, 5.0]), "t")


def test_points_too_close_for_a_slope_are_refused():
    """Found by make fuzz: spool 0 then 5e-324 made the initial flow gain infinite."""
    s = np.array([-1.0, -0.5, 0.0, 5e-324, 0.5, 1.0])
    q = np.array([-500.0, -300.0, 0.0, 100.0, 300.0, 500.0])
    with pytest.raises(FormatError, match=r"spool points 0 and 4.94066e-324 are closer than 0.001"):
        FlowCurve(s, q)
    s = np.linspace(-1.0, 1.0, 5)
    with pytest.raises(FormatError, match=r"not strictly increasing .* steps of at least 0.001"):
        FlowCurve(s, np.array([-500.0, -1e-9, 0.0, 300.0, 500.0]))
    curve = FlowCurve(s, np.array([-500.0, -1.0, 0.0, 300.0, 500.0]))
    assert curve.initial_gain() == pytest.approx((1.0 / 0.5 + 300.0 / 0.5) / 2)
