"""Shared fixtures: paths to the repository, the shipped samples and the read-only shared data."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
SAMPLE_DATA = ROOT / "sample_data"
SDOF_SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"


@pytest.fixture
def elcentro() -> Path:
    """The real El Centro 1940 record from ../shared (skips when the shared folder is absent)."""
    p = SHARED / "records" / "I-ELC180.AT2"
    if not p.is_file():
        pytest.skip("../shared/records/I-ELC180.AT2 not available")
    return p


@pytest.fixture
def thesis() -> str:
    """The thesis text (skips when absent)."""
    p = SHARED / "thesis.txt"
    if not p.is_file():
        pytest.skip("../shared/thesis.txt not available")
    return p.read_text(encoding="utf-8")


@pytest.fixture
def sdof_system() -> Path:
    """The shipped Table 4.1 system file."""
    return SDOF_SYSTEM


#: The ways a text file arrives from other systems: a UTF-8 byte-order mark (Windows
#: editors), CRLF (Windows) or CR (classic Mac OS) line ends.
LINE_END_VARIANTS = ("bom", "crlf", "cr")


def line_end_variant(data: bytes, variant: str) -> bytes:
    """``data`` (LF line ends) as one of :data:`LINE_END_VARIANTS`."""
    return {
        "bom": b"\xef\xbb\xbf" + data,
        "crlf": data.replace(b"\n", b"\r\n"),
        "cr": data.replace(b"\n", b"\r"),
    }[variant]
