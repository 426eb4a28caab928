"""``bipedrl bench``'s breakdown times each piece where the real loop calls it, once a step."""

from __future__ import annotations

from bipedrl.bench import PARTS, _prepare, _Timing
from bipedrl.config import compose
from bipedrl.experiment.run import run


def test_hybrid_breakdown_times_qref_and_updates_the_model_once_a_step(tmp_path) -> None:
    """With q_ref the controller updates the model itself: the breakdown times that update
    (no second one of its own, which the real loop does not run) and q_ref's step as its own
    part (it used to land in ``other``)."""
    cfg = _prepare(compose(["experiment=flat_halfstep", "controller=hybrid"]), 2.0)
    cfg.duration = 0.05
    timing, updates = _Timing(), []

    def on_built(b) -> None:
        model = b.controller.qref.model
        update = model.update

        def counted(state):
            updates.append(state.t)
            return update(state)

        model.update = counted
        timing.instrument(b)

    run(cfg.validate(), tmp_path, clock=timing, on_built=on_built)
    parts = timing.result()
    assert set(parts) == set(PARTS)
    assert timing.steps == 50
    assert len(updates) == timing.steps  # once a step
    assert len(set(updates)) == timing.steps  # at each step's own state
    for part in ("sense", "pad", "model", "qref", "P1", "P2_P3", "record", "apply", "physics"):
        assert parts[part] > 0.0, part
    assert parts["residual"] == 0.0
