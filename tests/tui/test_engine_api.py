"""The fake engine of the UI tests and the real Engine both have the surface of
lockctl.engine.EngineAPI (the protocol the app is typed against): same members, same
parameters, so a renamed or reshaped Engine method fails here, not only live."""

from __future__ import annotations

import inspect

import pytest

from lockctl.engine import Engine, EngineAPI
from tests.support.fake_engine import FakeEngine

METHODS = sorted(n for n, v in vars(EngineAPI).items() if callable(v) and not n.startswith("_"))


def params(fn: object) -> list[tuple[str, object]]:
    """(name, kind) of the parameters a caller of the protocol may pass (extra ones of the
    implementation must have defaults and are left out)."""
    sig = inspect.signature(fn)  # type: ignore[arg-type]
    return [
        (p.name, p.kind)
        for p in sig.parameters.values()
        if p.name != "self" and p.default is inspect.Parameter.empty
    ]


def test_the_protocol_lists_what_the_app_calls() -> None:
    assert {"start_lock", "stop_lock", "estop", "snapshot", "set_gains"} <= set(METHODS)
    assert "preflight" in EngineAPI.__annotations__


@pytest.mark.parametrize("impl", [Engine, FakeEngine])
@pytest.mark.parametrize("name", METHODS)
def test_each_engine_has_the_protocols_methods(impl: type, name: str) -> None:
    assert callable(getattr(impl, name, None)), f"{impl.__name__}.{name} is missing"
    assert params(getattr(impl, name)) == params(getattr(EngineAPI, name)), (impl, name)


def test_the_fake_has_the_attributes_too(tmp_path) -> None:
    from tests.support.fake_engine import FakeConfig

    fake = FakeEngine(FakeConfig(out_dir=tmp_path))
    assert hasattr(fake, "preflight")
    assert set(inspect.signature(Engine.snapshot).return_annotation.split()) == {"EngineSnapshot"}
