"""Faster Taichi frontend: memoise two pure steps it repeats for every inlined function.

Taichi's Python frontend turns each kernel's source into its IR on every start, even
when the offline cache then supplies the compiled code (the cache key needs the IR).
Taichi 1.7 (its last release series) repeats two steps that depend only on the
source each time a ``ti.func`` is inlined:

- the error-message header of every AST node (``ASTTransformerContext.get_pos_info``:
  the file, line and a caret line wrapped with ``textwrap``), built eagerly for each
  of the ~16,000 nodes the HD snake's kernels expand to; 72% of the calls repeat a
  node already seen;
- the source lines and file of the function (``inspect.getsourcelines``), for each of
  its ~380 inlined calls, and each of those lines passed through ``textwrap.fill``
  (tabs expanded, trailing spaces dropped: ~4,400 calls).

These results are functions of the source alone, so remembering them changes no
message and no IR; it shortens every warm start (docs/performance.md).

It patches the private Taichi symbols in :data:`PATCHED` for the whole process, and
only on Taichi 1.7. ``SNAKE_TAICHI_FAST_FRONTEND=0`` switches it off; the test suite
fails if one of those symbols disappears.

The headers that are built (the ~5,700 distinct nodes) wrap each source and caret
line to 80 columns with ``textwrap.TextWrapper``, which splits it into words with a
regular expression even when it fits; :class:`_FittingWrapper` returns such a line
as the wrapper would, without the split.
"""

from __future__ import annotations

import functools
import importlib
import os
import textwrap
from collections.abc import Callable
from typing import Any

_PATCHED_SERIES = (1, 7)  # the Taichi releases whose internals this was written for
SWITCH = "SNAKE_TAICHI_FAST_FRONTEND"  # "0": leave Taichi's frontend as it is
# (module, attribute path) of every Taichi symbol that memoise() replaces
PATCHED = (
    ("taichi.lang.ast.ast_transformer_utils", "ASTTransformerContext.get_pos_info"),
    ("taichi.lang.ast.ast_transformer_utils", "TextWrapper"),
    ("taichi.lang.kernel_impl", "getsourcelines"),
    ("taichi.lang.kernel_impl", "getsourcefile"),
    ("taichi.lang.kernel_impl", "textwrap"),
)


def enabled() -> bool:
    """Whether the memoised frontend is wanted (the environment switch) and fits this
    Taichi release."""
    import taichi as ti

    return os.environ.get(SWITCH, "1") != "0" and tuple(ti.__version__[:2]) == _PATCHED_SERIES


def missing_symbols() -> list[str]:
    """The entries of :data:`PATCHED` that this Taichi does not have."""
    missing = []
    for module, path in PATCHED:
        obj: Any = importlib.import_module(module)
        for part in path.split("."):
            obj = getattr(obj, part, None)
        if obj is None:
            missing.append(f"{module}.{path}")
    return missing


def memoise() -> None:
    """Install the memoised steps once (no-op when switched off, on other Taichi
    versions, or if a patched symbol is missing)."""
    from taichi.lang import kernel_impl
    from taichi.lang.ast import ast_transformer_utils

    if not enabled() or missing_symbols():
        return
    ctx_cls = ast_transformer_utils.ASTTransformerContext
    if getattr(ctx_cls.get_pos_info, "_memoised", False):
        return
    ctx_cls.get_pos_info = _memoised_pos_info(ctx_cls.get_pos_info)
    ast_transformer_utils.TextWrapper = _FittingWrapper
    kernel_impl.getsourcelines = _memoised_by_function(kernel_impl.getsourcelines)
    kernel_impl.getsourcefile = _memoised_by_function(kernel_impl.getsourcefile)
    kernel_impl.textwrap = _SourceTextwrap


def _memoised_pos_info(build: Callable[[Any, Any], str]) -> Callable[[Any, Any], str]:
    memo: dict[tuple, str] = {}

    def get_pos_info(ctx, node) -> str:
        # everything the header reads: the function (its file, name and source lines),
        # where those lines start, and the node's type and extent in them
        key = (
            ctx.func.func,
            ctx.lineno_offset,
            ctx.indent,
            type(node),
            node.lineno,
            node.end_lineno,
            node.col_offset,
            node.end_col_offset,
        )
        info = memo.get(key)
        if info is None:
            info = memo[key] = build(ctx, node)
        return info

    get_pos_info._memoised = True
    return get_pos_info


def _memoised_by_function(read: Callable[[Any], Any]) -> Callable[[Any], Any]:
    memo: dict[Any, Any] = {}

    def cached(func):
        if func not in memo:
            memo[func] = read(func)
        return memo[func]

    return cached


class _FittingWrapper(textwrap.TextWrapper):
    """``TextWrapper`` with a shortcut for a line that fits in ``width`` columns.

    With the defaults Taichi uses, a fitting line of printable ASCII (no tabs, only
    spaces for whitespace) comes back as one line without its trailing spaces, or as
    no line if it is blank; anything else takes the full algorithm.
    """

    def fits(self, text: str) -> bool:
        """Whether ``text`` takes the shortcut."""
        return len(text) <= self.width and text.isascii() and text.isprintable()

    def wrap(self, text: str) -> list[str]:
        if self.fits(text):
            line = text.rstrip(" ")
            return [line] if line else []
        return super().wrap(text)


class _SourceTextwrap:
    """The ``textwrap`` functions Taichi's kernel_impl calls, ``fill`` memoised per line."""

    dedent = staticmethod(textwrap.dedent)
    fill = staticmethod(functools.lru_cache(maxsize=None)(textwrap.fill))
