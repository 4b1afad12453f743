"""One-line reprs for the package's records: ``record_repr("Task", arm=..., K=...)`` gives
``Task(arm=..., K=...)`` with arrays as ``array(shape)`` and long values cut, so that a notebook
cell or a log line shows what an object is without dumping its arrays or models."""

from __future__ import annotations

from typing import Any

import numpy as np

#: The longest repr of one field's value before it is cut with "...".
FIELD_LIMIT = 60


def short(value: Any, shapes: bool = False) -> str:
    """A value as it reads in a one-line repr: small arrays by value (all arrays by shape with
    ``shapes``), larger ones by shape, long text cut."""
    if isinstance(value, np.ndarray):
        if not shapes and value.size <= 6 and value.ndim <= 1:
            return np.array2string(value, precision=4, separator=", ").replace("\n", "")
        return f"array{value.shape}"
    if isinstance(value, float):
        return f"{value:.6g}"
    text = repr(value).replace("\n", " ")
    return text if len(text) <= FIELD_LIMIT else text[: FIELD_LIMIT - 3] + "..."


def record_repr(name: str, *args: Any, **fields: Any) -> str:
    """``name(arg, key=value, ...)`` on one line, each value through ``short``."""
    parts = [short(a) for a in args] + [f"{k}={short(v)}" for k, v in fields.items()]
    return f"{name}({', '.join(parts)})"


def batch_repr(obj: Any) -> str:
    """A batched record (a dataclass whose arrays have a leading batch axis B) as its batch size
    and its fields' shapes."""
    import dataclasses

    values = [getattr(obj, f.name) for f in dataclasses.fields(obj) if f.repr]
    sizes = [len(v) for v in values if isinstance(v, np.ndarray) and v.ndim]
    fields = ", ".join(f.name for f in dataclasses.fields(obj) if f.repr)
    return f"{type(obj).__name__}(B={sizes[0] if sizes else 0}; {fields})"


def html_table(caption: str, rows: dict[str, Any]) -> str:
    """A small HTML table (a notebook's ``_repr_html_``): one row per item, values through ``short``."""
    import html

    body = "".join(
        f"<tr><th style='text-align:left'>{html.escape(str(k))}</th><td>{html.escape(short(v))}</td></tr>"
        for k, v in rows.items()
    )
    return f"<table><caption>{html.escape(caption)}</caption>{body}</table>"
