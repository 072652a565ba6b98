"""The memoised Taichi frontend (snake_taichi.physics.frontend) keeps Taichi's error messages."""

import inspect
import textwrap
from pathlib import Path

import pytest
import taichi as ti
from taichi.lang import kernel_impl
from taichi.lang.ast import ast_transformer_utils
from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext

import snake_taichi
from snake_taichi.physics import backend, frontend

spare_value = 1.0  # as long a name as not_defined: its node spans the same columns


@ti.func
def _shifted(x, broken: ti.template()):
    y = x
    if ti.static(not broken):
        y = x + spare_value
    if ti.static(broken):
        y = x + not_defined  # noqa: F821
    return y


def _line_of(func, text: str) -> int:
    lines, start = inspect.getsourcelines(func)
    return start + next(k for k, line in enumerate(lines) if text in line)


def test_memoised_frontend_names_the_failing_line_after_inlining_the_same_function():
    backend.init("cpu")
    assert getattr(ASTTransformerContext.get_pos_info, "_memoised", False)
    f = ti.field(ti.f32, 4)

    @ti.kernel
    def fine():
        for i in f:
            f[i] = _shifted(f[i], False) + _shifted(f[i], False)

    @ti.kernel
    def broken():
        for i in f:
            f[i] = _shifted(f[i], True)

    fine()  # fills the memo: _shifted inlined twice, spare_value's node where not_defined's is
    with pytest.raises(ti.TaichiCompilationError) as err:
        broken()
    message = str(err.value)
    line = _line_of(_shifted, "not_defined")
    assert f"line {line}, in _shifted:" in message
    assert "y = x + not_defined" in message
    # the caret line marks the undefined name, not another node of the same line
    source = next(m for m in message.splitlines() if "y = x + not_defined" in m)
    carets = message.splitlines()[message.splitlines().index(source) + 1]
    assert carets.strip() == "^" * len("not_defined")
    assert source.index("not_defined") == carets.index("^")


def _lines_to_wrap() -> list[str]:
    """Every line of this package's and Taichi's Python sources, each also as the caret
    line Taichi pads under it, and edge cases around the 80-column width."""
    lines = []
    for root in (Path(snake_taichi.__file__).parent, Path(ti.__file__).parent):
        for path in sorted(root.rglob("*.py")):
            lines += path.read_text(encoding="utf-8").splitlines()
    carets = [" " * (len(t) // 3) + "^" * (len(t) // 2) for t in lines]
    carets = [c + " " * (len(t) - len(c)) for c, t in zip(carets, lines, strict=True)]
    edges = ["", " ", " " * 80, " " * 81, "x" * 80, "x" * 81, " " * 79 + "x", "a-b " * 20]
    edges += ["\tx = 1", "x = 1  \t", "y = 'é'   ", "z\x0bw", "    " + "word " * 15 + "  "]
    return lines + carets + edges


def test_fitting_wrapper_wraps_every_line_as_textwrap_does():
    fast, full = frontend._FittingWrapper(width=80), textwrap.TextWrapper(width=80)
    lines = _lines_to_wrap()
    assert len(lines) > 50_000
    shortcut = 0
    for line in lines:
        assert fast.wrap(line) == full.wrap(line), repr(line)
        shortcut += fast.fits(line)
    assert shortcut > 0.9 * len(lines)  # the shortcut is what the check exercised


def test_memoise_installs_the_fitting_wrapper_and_the_memoised_fill():
    backend.init("cpu")
    assert ast_transformer_utils.TextWrapper is frontend._FittingWrapper
    fill = kernel_impl.textwrap.fill
    assert fill is frontend._SourceTextwrap.fill
    for line in ("\tx = 1  ", "    y = 2", "", "  "):
        assert fill(line, tabsize=4, width=9999) == textwrap.fill(line, tabsize=4, width=9999)
    hits = fill.cache_info().hits
    fill("    y = 2", tabsize=4, width=9999)
    assert fill.cache_info().hits == hits + 1


def test_every_patched_taichi_symbol_exists():
    """A Taichi 1.7 release without one of them would silently lose the shim: fail."""
    assert ti.__version__[:2] == (1, 7)
    assert frontend.missing_symbols() == []
    assert frontend.enabled()


def test_switched_off_frontend_leaves_taichi_untouched():
    import os
    import subprocess
    import sys

    code = (
        "from snake_taichi.physics import backend, frontend\n"
        "from taichi.lang.ast import ast_transformer_utils as u\n"
        "import textwrap\n"
        "backend.init('cpu')\n"
        "print(frontend.enabled(), u.TextWrapper is textwrap.TextWrapper,\n"
        "      getattr(u.ASTTransformerContext.get_pos_info, '_memoised', False))\n"
    )
    env = dict(os.environ, **{frontend.SWITCH: "0"})
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1].split() == ["False", "True", "False"]


def test_offline_cache_is_large_enough_not_to_evict_the_suites_kernels():
    # at Taichi's default 100 MB (LRU) the presets' and the suite's kernels evicted each
    # other (the cache held 92 MB and recompiled on every run): the backend raises it
    from taichi.lang import impl

    backend.init("cpu")
    assert impl.current_cfg().offline_cache_max_size_of_files == backend.OFFLINE_CACHE_BYTES
    assert backend.OFFLINE_CACHE_BYTES >= 1 << 30
