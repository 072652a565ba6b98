"""The memoised Taichi frontend (snake_taichi.frontend) keeps Taichi's error messages."""

import inspect

import pytest
import taichi as ti
from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext

from snake_taichi import backend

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
