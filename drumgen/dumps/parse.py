"""Parsing one frame's atom block: one call to pandas' C reader (correctly rounded float64),
checked against the header's atom count and columns.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import pandas as pd

from drumgen.dumps.errors import DumpFormatError, _show
from drumgen.dumps.frame import INT_COLUMNS, Frame, _readonly
from drumgen.dumps.scanner import _Entry, _line_at

# pandas >= 3.1 parses floats with one correctly rounded converter; older versions need
# float_precision="round_trip" for that (their default converter can be off by one ulp).
_PD_VERSION = tuple(int(p) for p in pd.__version__.split(".")[:2] if p.isdigit())
_FLOAT_PRECISION = None if _PD_VERSION >= (3, 1) else "round_trip"
_CSV_KW: dict[str, Any] = {"header": None, "engine": "c", "dtype": np.float64}
if _FLOAT_PRECISION is not None:
    _CSV_KW["float_precision"] = _FLOAT_PRECISION

# The C reader under pandas.read_csv, called directly: the same tokenizer and converter
# without read_csv's per-call set-up (about 0.3 ms, a fifth of a 2400-atom frame). It is
# pandas-internal, so any sign of a changed interface switches to read_csv for good.
try:
    from pandas._libs.parsers import STR_NA_VALUES as _NA_VALUES
    from pandas._libs.parsers import TextReader as _TextReader
except ImportError:  # pragma: no cover - depends on the pandas version
    _TextReader = None
_TEXT_READER_KW: dict[str, Any] = {
    "delimiter": " ", "header": None, "dtype": np.dtype(np.float64), "na_filter": True,
    "na_values": set(_NA_VALUES) if _TextReader is not None else set(), "na_fvalues": set(),
    "keep_default_na": True, "skiprows": set(), "converters": {}, "usecols": None,
    "skip_blank_lines": True, "float_precision": _FLOAT_PRECISION, "quoting": 0,
    "quotechar": '"', "doublequote": True, "escapechar": None, "skipinitialspace": False,
    "lineterminator": None, "decimal": ".", "thousands": None, "comment": None,
    "true_values": None, "false_values": None, "allow_leading_cols": True,
    "encoding_errors": "strict", "on_bad_lines": 0, "dtype_backend": "numpy",
}


def _columns_of(block: bytes, sep: str) -> list[np.ndarray]:
    """The whitespace-separated table in ``block`` as float64 columns (pandas' C reader).
    Raises ValueError / pandas ParserError for data it cannot convert."""
    global _TextReader
    if sep == " " and _TextReader is not None:
        try:
            reader = _TextReader(io.BytesIO(block), **_TEXT_READER_KW)
            try:
                table = reader.read()
            finally:
                reader.close()
        except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
            raise  # the data: not a table of numbers
        except Exception:  # pandas changed its internals: use read_csv from now on
            _TextReader = None
        else:
            cols = [np.asarray(table[k]) for k in sorted(table)]
            if all(c.dtype == np.float64 for c in cols):
                return cols
            raise ValueError("not all columns are numbers")
    df = pd.read_csv(io.BytesIO(block), sep=sep, **_CSV_KW)
    return [df[c].to_numpy() for c in df.columns]


# --------------------------------------------------------------------------------------------
# Parsing one atom block
# --------------------------------------------------------------------------------------------


def _parse_block(block: bytes, entry: _Entry, path: str) -> np.ndarray:
    """The atom block as a C-contiguous (ncol, natoms) float64 array (one row per column);
    DumpFormatError names the bad line.

    Fast path: pandas' C tokenizer on single spaces (LAMMPS and LIGGGHTS separate fields by one
    space; a trailing space adds an all-empty last column that is dropped). A NaN in the result
    is either a literal ``nan`` or a missing field, so it sends the block on to the whitespace
    tokenizer plus a token count, and any mismatch to the line-by-line check.
    """
    natoms, ncol = entry.natoms, len(entry.columns)
    if natoms == 0:
        if block.strip():
            return _parse_checked(block, entry, path)
        return np.empty((ncol, 0))
    if block.count(b"\n") != natoms:  # pandas skips blank lines, so count the lines
        return _parse_checked(block, entry, path)
    for sep in (" ", r"\s+"):
        try:
            cols = _columns_of(block, sep)
        except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
            continue
        if len(cols) == ncol + 1 and sep == " " and np.isnan(cols[-1]).all():
            cols.pop()
        if len(cols) != ncol or cols[0].shape[0] != natoms:
            continue
        arr = np.stack(cols)
        if not np.isnan(arr).any():
            return arr
        # NaN: a literal 'nan', a line with fewer fields (pandas fills it), or a token pandas
        # reads as missing ('NA', 'null', 'N/A'): the line-by-line check tells them apart
        break
    return _parse_checked(block, entry, path)


def _parse_checked(block: bytes, entry: _Entry, path: str) -> np.ndarray:
    """Slow, line-by-line parse that raises DumpFormatError at the first bad line."""
    ncol = len(entry.columns)
    lines = block.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()

    def error(i: int, problem: str, expected: str) -> DumpFormatError:
        return DumpFormatError(path, _line_at(path, entry.data_offset) + i, problem, expected)

    import re

    token = re.compile(rb"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|"
                       rb"infinity)", re.IGNORECASE)
    out = np.empty((len(lines), ncol))
    for i, line in enumerate(lines):
        fields = line.split()
        if len(fields) != ncol:
            raise error(i, f"atom line has {len(fields)} fields",
                        f"expected {ncol}: {' '.join(entry.columns)}")
        for j, field in enumerate(fields):
            if token.fullmatch(field) is None:
                raise error(i, f"column {entry.columns[j]!r}: {_show(field)} is not a number",
                            "expected a float or an integer")
            out[i, j] = float(field)
    if len(lines) != entry.natoms:
        raise error(0, f"the frame at step {entry.step} has {len(lines)} atom lines",
                    f"expected {entry.natoms} from its 'ITEM: NUMBER OF ATOMS'")
    return np.ascontiguousarray(out.T)


def _frame_from_block(cols: np.ndarray, entry: _Entry, path: str) -> Frame:
    """Type, sort and wrap a parsed block ((ncol, natoms), atoms in file order)."""
    names = entry.columns
    index = {name: j for j, name in enumerate(names)}

    def line_of(row: int) -> int:
        return _line_at(path, entry.data_offset) + row

    ints: dict[str, np.ndarray] = {}
    for name in INT_COLUMNS.intersection(names):
        values = cols[index[name]]
        as_int = values.astype(np.int64)
        bad = np.flatnonzero(as_int != values)
        if bad.size:
            raise DumpFormatError(path, line_of(int(bad[0])),
                                  f"column {name!r}: {float(values[bad[0]])!r} is not an integer",
                                  "expected an integer")
        ints[name] = as_int
    if "id" in ints and entry.natoms > 1:
        ids = ints["id"]
        if not bool(np.all(ids[1:] > ids[:-1])):
            order = np.argsort(ids, kind="stable")
            sorted_ids = ids[order]
            dup = np.flatnonzero(sorted_ids[1:] == sorted_ids[:-1])
            if dup.size:
                first = np.flatnonzero(ids == sorted_ids[dup[0]])
                raise DumpFormatError(
                    path, line_of(int(first[1])),
                    f"atom id {sorted_ids[dup[0]]} appears again (first at line "
                    f"{line_of(int(first[0]))})", "unique atom ids",
                )
            cols = cols[:, order]
            ints = {name: a[order] for name, a in ints.items()}
    _readonly(cols)
    data = {name: (_readonly(ints[name]) if name in ints else cols[j])
            for j, name in enumerate(names)}
    return Frame._trusted(entry.step, names, data, entry.natoms, entry.box, entry.time,
                          entry.boundary)
