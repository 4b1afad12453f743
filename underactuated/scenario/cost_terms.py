"""Cost terms of a scenario: ``"package.module:function"`` references (what a saved run can import
again), the callables they name (imported only when the scenario scores), and the in-process
callables that no other process can import (kept as they are: ``ScenarioConfig.require_portable``)."""

from __future__ import annotations

import importlib
import re
from typing import Any

from ..exceptions import ScenarioError


def reference(fn: Any) -> str:
    """``"module:function"`` of a module-level function (what a saved run can import again), or
    a ScenarioError saying why another process could not import ``fn``."""
    ref = f"{getattr(fn, '__module__', None)}:{getattr(fn, '__qualname__', None)}"
    if ref.startswith("__main__:"):
        raise ScenarioError(
            f"cost term {term_name(fn)} is defined in the notebook or script being run (__main__): no "
            'other process can import it; put it in a module and give it, or "module:function"'
        )
    try:
        same = import_term(ref) is fn
    except ScenarioError:
        same = False
    if not same:
        raise ScenarioError(
            f"cost term {term_name(fn)} cannot be imported by name (a lambda, a local function or "
            'an object): define it at module level in a module and give it, or "module:function"'
        )
    return ref


def term_name(fn: Any) -> str:
    return repr(getattr(fn, "__qualname__", None) or fn)


def kept_term(term: Any) -> Any:
    """A callable cost term as its ``"module:function"`` reference if another process can import
    it, else the callable itself (in-process only)."""
    try:
        return reference(term)
    except ScenarioError:
        return term


def split_reference(ref: Any) -> tuple[str, str]:
    """``(module, function)`` of a ``cost_terms`` entry, or a ScenarioError naming the form."""
    if (
        not isinstance(ref, str)
        or not re.fullmatch(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*", ref)
        or ref.startswith("__main__:")
    ):
        raise ScenarioError(
            f'cost_terms entry {ref!r}: a reference "package.module:function" to a function '
            "term(raw: RawScores) -> (B,) added to the objective (not in __main__)"
        )
    module, name = ref.split(":")
    return module, name


def import_term(ref: Any) -> Any:
    """The callable a ``cost_terms`` entry ``"package.module:function"`` names (imported now)."""
    module, name = split_reference(ref)
    try:
        fn = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ScenarioError(
            f"cost_terms entry {ref!r} cannot be imported ({type(exc).__name__}: {exc}); it must "
            "be importable wherever the scenario runs (its workers and later loads too)"
        ) from None
    except SystemExit as exc:  # the module's own code exited: not the whole process, silently
        raise ScenarioError(
            f"cost_terms entry {ref!r}: importing {module} called sys.exit({exc.code!r}); a cost term's module must "
            "import without exiting"
        ) from None
    except Exception as exc:  # the module's own code raised while it was imported
        reason = " ".join(str(exc).split())[:300]
        raise ScenarioError(
            f"cost_terms entry {ref!r}: importing {module} raised {type(exc).__name__}"
            f"{': ' + reason if reason else ''}; fix the module"
        ) from exc
    if not callable(fn):
        raise ScenarioError(f"cost_terms entry {ref!r} is not callable")
    return fn
