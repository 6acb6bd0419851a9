"""Channel expressions of a recorded test: arithmetic of named columns (Eqs. 8.2-8.7).

A sensor combination such as the relative displacement of the shake-table test,
``(D_N + 2*D_M + D_S)/4 - D_T`` (Eq. 8.2), or the EFT damper force ``L_W - L_E``
(Eq. 8.7), is written as an expression over the file's column names.  Only numbers,
column names, ``+ - * /``, unary minus and parentheses are allowed; the expression is
parsed with :mod:`ast` and evaluated on arrays, never with ``eval``.
"""

from __future__ import annotations

import ast
from collections.abc import Mapping

import numpy as np

from ..errors import OptionError

_BINARY = {
    ast.Add: np.add,
    ast.Sub: np.subtract,
    ast.Mult: np.multiply,
    ast.Div: np.divide,
}


def _parse(text: str, where: str) -> ast.expr:
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise OptionError(f"{where}: {text!r} is not an expression of column names") from None
    return tree.body


def names(text: str, where: str = "channel expression") -> list[str]:
    """Column names an expression uses, in order of first appearance.

    Raises
    ------
    OptionError
        For anything but numbers, names, ``+ - * /``, unary minus and parentheses.
    """
    out: list[str] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.Name):
            if node.id not in out:
                out.append(node.id)
        elif isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise OptionError(f"{where}: {text!r}: {node.value!r} is not a number")
        elif isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            visit(node.left)
            visit(node.right)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            visit(node.operand)
        else:
            raise OptionError(
                f"{where}: {text!r}: only column names, numbers, + - * / and parentheses "
                "are allowed"
            )

    visit(_parse(text, where))
    return out


def evaluate(
    text: str, columns: Mapping[str, np.ndarray], where: str = "channel expression"
) -> np.ndarray:
    """Evaluate an expression on the columns (arrays of equal length).

    Raises
    ------
    OptionError
        For a name that is not a column (the message lists the columns), a forbidden
        construct, or a result that is not finite (e.g. a division by a zero column).
    """
    for name in names(text, where):
        if name not in columns:
            raise OptionError(
                f"{where}: {text!r} uses {name!r}, which is not a column; "
                f"columns: {', '.join(columns)}"
            )

    def ev(node: ast.AST):
        if isinstance(node, ast.Name):
            return np.asarray(columns[node.id], dtype=float)
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.UnaryOp):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        assert isinstance(node, ast.BinOp)
        return _BINARY[type(node.op)](ev(node.left), ev(node.right))

    n = len(next(iter(columns.values()))) if columns else 0
    with np.errstate(divide="ignore", invalid="ignore"):
        value = ev(_parse(text, where))
    out = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    bad = np.flatnonzero(~np.isfinite(out))
    if bad.size:
        raise OptionError(f"{where}: {text!r} is not finite at sample {int(bad[0])}")
    return out


def is_column(text: str) -> bool:
    """True when the expression is a single name (a plain column mapping)."""
    try:
        node = ast.parse(text.strip(), mode="eval").body
    except SyntaxError:
        return False
    return isinstance(node, ast.Name)


__all__ = ["evaluate", "is_column", "names"]
