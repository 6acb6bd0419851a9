"""Build the Appendix 6 C listing (``eft_nonlinear.c``) from the thesis text at test time.

The listing is the thesis's own code, so it is not kept in the repository: tests that
compile it read ``../shared/thesis.txt`` and skip when it is absent.  The one fix the
printed listing needs is applied: ``lead_coefficients_transferfunction()`` uses an
undefined ``T``, read here as the lead time ``Tl``.
"""

from __future__ import annotations

import re


def listing_from_thesis(thesis: str) -> str:
    """Return the text of eft_nonlinear.c as printed in Appendix 6 (with T read as Tl)."""
    a6 = thesis.index("DIGITAL VELOCITY COMPENSATION IN C LANGUAGE")
    start = thesis.index("/******", a6)
    header = thesis.index("FILE: eft_nonlinear.h", start)
    end = thesis.rindex("/*****", start, header)
    lines = [ln.rstrip() for ln in thesis[start:end].splitlines() if ln.strip() != "```"]
    # A closing brace repeated at a page break of the printed text is unmatched: drop it.
    kept, depth = [], 0
    for ln in lines:
        opens, closes = ln.count("{"), ln.count("}")
        if ln.strip() == "}" and depth == 0:
            continue
        depth += opens - closes
        kept.append(ln)
    code = "\n".join(kept) + "\n"
    # The printed coefficients use T, which the listing never defines; it is the lead time Tl.
    return re.sub(r"\bT/DT\b", "Tl/DT", code)


def routines_for_strict_build(listing: str) -> str:
    """lookup(), lead() and lead_coefficients_transferfunction() from the listing, without
    the unused ``int i;`` of lead() (the only -Wall complaint in these routines)."""
    lead = function_source(listing, "lead").replace("    int i;\n", "", 1)
    return "\n".join(
        [
            function_source(listing, "lead_coefficients_transferfunction"),
            lead,
            function_source(listing, "lookup"),
        ]
    )


def function_source(listing: str, name: str) -> str:
    """Return one function definition (``<type> name() {...}``) from the listing."""
    m = re.search(rf"^\w+\s+{re.escape(name)}\(\)\s*$", listing, flags=re.M)
    if m is None:
        raise ValueError(f"function {name} not found in the listing")
    i = listing.index("{", m.end())
    depth = 0
    for j in range(i, len(listing)):
        depth += {"{": 1, "}": -1}.get(listing[j], 0)
        if depth == 0:
            return listing[m.start() : j + 1] + "\n"
    raise ValueError(f"unbalanced braces in {name}")
