"""Edits to a running simulation: live fields apply from the next sample, others need a restart."""

from app.config.live import classify_changes, refused_once_started
from app.config.loader import load_config
from app.simulate import simulate


def test_classification():
    cfg = load_config("case2")
    new = load_config(
        "case2",
        {"fttsmc.k1": 1.0, "allocator.k_T1": 1450, "pmpc.Np": 20, "observer.neurons": 5, "disturbance.amplitude": 20},
    )
    live, restart = classify_changes(cfg, new, k_next=100)
    assert live == ["allocator.k_T1", "disturbance.amplitude", "fttsmc.k1"]
    assert restart == ["observer.neurons", "pmpc.Np"]
    live, restart = classify_changes(cfg, load_config("case2", {"allocator.k_T1": 1450}), k_next=1401)
    assert restart == ["allocator.k_T1"], "k_T1 already passed"


def test_live_update_applies_from_the_next_sample():
    cfg = load_config("case2", {"duration": 1.0})
    sent = []

    def updates():
        if not sent:
            sent.append(True)
            return {"disturbance.amplitude": 0.0, "fttsmc.k1": 2.0, "pmpc.Np": 10}
        if len(sent) == 1:
            sent.append(True)
            return {"disturbance.amplitude": 0.0, "fttsmc.k1": 2.0}
        return None

    run = simulate(cfg, updates=updates, callback_every=20)
    kinds = [(e.kind, e.k) for e in run.events]
    assert ("update_needs_restart", 1) in kinds, kinds
    applied = [e for e in run.events if e.kind == "config_updated"]
    assert len(applied) == 1 and applied[0].k == 21, kinds
    k = applied[0].k
    assert abs(run.log.tau_d[k - 1]).max() > 1.0 and abs(run.log.tau_d[k:]).max() == 0.0
    assert run.in_force.fttsmc.k1 == (2.0,) * 6 and run.in_force.pmpc.Np == cfg.pmpc.Np
    assert [(e.k, e.overrides) for e in run.config.edits] == [(21, {"disturbance.amplitude": 0.0, "fttsmc.k1": 2.0})]


def test_the_fields_that_decide_the_start_of_the_transition_are_refused_once_it_started():
    assert refused_once_started(["allocator.signal_range", "allocator.trigger"], None) == [], "not started yet"
    refused = refused_once_started(["fttsmc.k1", "allocator.signal_range", "allocator.trigger"], 9.04)
    assert [field for field, _ in refused] == ["allocator.signal_range", "allocator.trigger"], refused
    assert all("already started (by t = 9.04 s" in why for _, why in refused), refused
