"""The tests' shared run cache (tests/run_cache.py): one simulation per
scenario, however a test spells its arguments."""

import run_cache
from run_cache import RunCache


def test_one_run_per_scenario_however_it_is_named(monkeypatch):
    simulated = []
    monkeypatch.setattr(run_cache, "run", lambda scenario: (simulated.append(scenario) or ("log", "summary", "built")))
    cache = RunCache(lambda name, text="": f"{name}|{text}")
    first = cache.get("spatial")
    assert first == ("spatial|", "log", "summary", "built")
    assert cache.get("spatial", "") is first and cache.get(name="spatial", text="") is first
    assert cache.get("spatial", "{duration: 1}")[0] == "spatial|{duration: 1}"
    assert simulated == ["spatial|", "spatial|{duration: 1}"]
