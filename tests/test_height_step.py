"""A height step of the ground under a footstep (issue 13): the pad law on a level of its own,
the block under the footstep the config names, the robot standing on it, and the config's
refusals. Units SI.

Measured on this machine, for the record: standing 1.5 s on a block 3 cm up (or in a pit 3 cm
down) under both feet, the pads sink by 0.743 mm as on flat ground, the soles rest at h − δ and
the sensors differ from the flat run's by ≤ 1.1 mN; the half-step's swing foot lands 116 ms
early on a block 2 cm up (0.458 s against 0.574 s on flat ground); `experiment=flat_halfstep`
with height 0 gives the metrics.csv of before the change (sha256 bcf0c8fd…).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import measure_plant as M
import numpy as np
import pandas as pd
import pytest
from reference_kernels import pad_forces_vectorised

from bipedrl.config import compose
from bipedrl.errors import ConfigError
from bipedrl.robot.frames import ground_rotation
from bipedrl.sim.footpad import FootpadParams, Pad, PadState, pad_forces
from bipedrl.sim.ground import MARGIN, Block, corner_levels, footstep_block, ground_boxes

PARAMS = FootpadParams()


# ----------------------------------------------------------------------- the pad law
def test_the_pad_on_a_level_is_the_pad_on_the_plane_moved_up() -> None:
    """Corners ℓ higher along the normal over a level ℓ get the forces, sensor readings and
    memory they get over the plane (seeded random states on an inclined ground, in and out of
    contact); the compiled and numpy forms agree with levels too."""
    rng = np.random.default_rng(3)
    R = ground_rotation(3.0, -2.0)
    n = R[:, 2]
    lev = rng.choice([0.0, 0.03, -0.05], size=(2, 4))
    plane, up, vec = PadState(), PadState(), PadState()
    for _ in range(200):
        p = rng.normal(size=(2, 4, 3)) * 0.1
        p[..., 2] = 0.0
        p = p @ R.T - rng.uniform(-0.003, 0.003, (2, 4, 1)) * n
        v = rng.normal(size=(2, 4, 3)) * 0.05
        q = p + lev[..., None] * n
        fa, na = pad_forces(p, v, R, PARAMS, plane)
        fb, nb = pad_forces(q, v, R, PARAMS, up, level=lev)
        fc, nc = pad_forces_vectorised(q, v, R, PARAMS, vec, level=lev)
        np.testing.assert_allclose(fb, fa, atol=1e-6)  # rounding of positions ~0.05 m apart
        np.testing.assert_allclose(nb, na, atol=1e-6)
        np.testing.assert_allclose(fc, fb, atol=1e-9)
        np.testing.assert_allclose(nc, nb, atol=1e-9)
        assert (up.in_contact == plane.in_contact).all()


def test_levels_drop_at_an_edge_and_rise_only_above_the_top() -> None:
    """A corner over a raised block takes its top only once it is above it (no corner appears
    deep inside the pad: the block has no side faces); leaving the block it drops at once."""
    blk = Block(0.0, 1.0, -0.5, 0.5, 0.03)
    R = np.eye(3)
    lev = np.zeros((2, 4))
    p = np.zeros((2, 4, 3))
    p[..., 0] = -0.2
    p[..., 2] = 0.01
    lev = corner_levels(blk, lev, p, R)
    assert (lev == 0).all()  # off the block
    p[0, :2, 0] = 0.2  # two corners of foot 0 move over the block 1 cm up: below its top
    lev = corner_levels(blk, lev, p, R)
    assert (lev == 0).all()
    p[0, :2, 2] = 0.031  # lifted above the top
    lev = corner_levels(blk, lev, p, R)
    assert (lev[0, :2] == 0.03).all() and (lev[0, 2:] == 0).all() and (lev[1] == 0).all()
    p[0, :2, 2] = 0.029  # pressed into the top's pad: it stays on the top
    lev = corner_levels(blk, lev, p, R)
    assert (lev[0, :2] == 0.03).all()
    p[0, :2, 0] = 1.2  # slid off the front edge: down at once
    assert (corner_levels(blk, lev, p, R) == 0).all()


def test_a_pad_placed_on_a_block_starts_on_its_level() -> None:
    R = np.eye(3)
    pad = Pad(PARAMS, 1e-3, R, Block(0.0, 1.0, -0.5, 0.5, -0.04))
    p = np.zeros((2, 4, 3))
    p[1, :, 0] = 2.0  # foot 1 beside the pit
    pad.reset(p)
    assert (pad.level[0] == -0.04).all() and (pad.level[1] == 0).all()


def test_ground_boxes_rise_to_the_block_and_frame_the_pit() -> None:
    """The boxes' top faces: the plane (z = 0) and the block's top; a pit: its floor inside
    the outline and the plane around it, and the slabs do not overlap."""
    half = (50.0, 50.0, 0.5)
    up = ground_boxes(Block(1.0, 2.0, -0.2, 0.1, 0.03), half)
    assert [round(c[2] + h[2], 12) for h, c in up] == [0.0, 0.03]
    pit = ground_boxes(Block(1.0, 2.0, -0.2, 0.1, -0.03), half)
    tops = [round(c[2] + h[2], 12) for h, c in pit]
    assert tops == [-0.03, 0.0, 0.0, 0.0, 0.0]
    rims = [(c[0] - h[0], c[0] + h[0], c[1] - h[1], c[1] + h[1]) for h, c in pit[1:]]
    area = sum((x1 - x0) * (y1 - y0) for x0, x1, y0, y1 in rims)
    assert area == pytest.approx(100 * 100 - 1.0 * 0.3)  # the plane but the pit, no overlap
    assert ground_boxes(None, half) == [(half, (0.0, 0.0, -0.5))]


# ----------------------------------------------------------------------- where the block is
def test_the_block_lies_under_its_footstep_only() -> None:
    """On the walk, footstep k's block covers the landing footprint of k with its margin, no
    other footprint of either foot, and its edges lie halfway along the swings in and out."""
    from bipedrl.experiment.build import _height_step
    from bipedrl.experiment.gaitcache import plan_cached
    from bipedrl.gait.config import gait_for_run
    from bipedrl.gait.landings import landings
    from bipedrl.robot.params import RobotParams
    from bipedrl.robot.urdf import foot_sole_offset

    params = RobotParams()
    cfg = compose(["experiment=flat_walk", "terrain.height_step.height=0.02"])
    gait = plan_cached(params, gait_for_run(cfg.gait, cfg.dt, cfg.duration))  # as build plans it
    steps = landings(gait)
    assert len(steps) == cfg.gait.n_steps
    assert [s.foot for s in steps[:3]] == ["right", "left", "right"]
    corners = params.sole_sensor_positions() + foot_sole_offset(params)
    prints = [s.at[:2] + corners[:, :2] for s in steps] + [gait.foot_pos[0, f, :2] + corners[:, :2]
                                                           for f in (0, 1)]
    for k in (1, 4, cfg.gait.n_steps):
        cfg.terrain.height_step.step = k
        b = _height_step(cfg, params, gait)
        assert b is not None and b.height == 0.02
        for i, fp in enumerate(prints):
            inside = b.height_at(fp[:, 0], fp[:, 1]) == 0.02
            assert inside.all() if i == k - 1 else not inside.any(), (k, i)
        s = steps[k - 1]
        assert b.x0 == pytest.approx(min((s.lift_off[0] + s.at[0]) / 2 + 0.045,
                                         s.at[0] - 0.08 - MARGIN))
        if s.next_landing is not None:
            assert b.x1 == pytest.approx((s.at[0] + s.next_landing[0]) / 2 + 0.045)
    with pytest.raises(ValueError, match="shorter than the sole"):
        footstep_block(np.array([0.1, 0.0]), np.zeros(2), None, corners, 0.02)


# ----------------------------------------------------------------------- the robot on it
@pytest.fixture(scope="module")
def standing() -> dict:
    """The stand experiment on flat ground, then on a block 3 cm up and in a pit 3 cm down
    under both feet (the same controller, start and pad preload)."""
    from bipedrl.robot.params import RobotParams
    from bipedrl.sim.biped import Biped

    b = M.built("experiment=stand")
    out = {"flat": M.simulate(b, 1500)}
    out["mg"] = b.plant.mass * M.G
    for h in (0.03, -0.03):
        b.plant.close()
        b.plant = Biped(RobotParams(), b.cfg.contact, b.cfg.terrain, b.cfg.dt,
                        tempfile.mkdtemp(), block=Block(-0.3, 0.5, -0.3, 0.3, h))
        b.sink, b.tilt = b.plant.preload(b.init, b.pivot, None)
        out[h] = M.simulate(b, 1500)
    b.plant.close()
    return out


@pytest.mark.parametrize("h", [0.03, -0.03], ids=["block", "pit"])
def test_standing_on_a_block_sinks_as_on_flat_ground_at_its_height(standing, h: float) -> None:
    last = slice(1000, None)
    flat, r = standing["flat"], standing[h]
    assert r["fz"][last].mean() == pytest.approx(standing["mg"], rel=1e-4)  # static balance
    assert r["defl"][last].mean() == pytest.approx(flat["defl"][last].mean(), rel=1e-4)
    z = r["cp"][last][..., 2].mean()  # the soles rest the pad's deflection below the top
    assert z == pytest.approx(h - r["defl"][last].mean(), abs=1e-6)
    assert np.abs(r["F"] - flat["F"]).max() < 0.05  # N: the same stand, moved by h


def test_the_half_step_lands_early_on_a_raised_footstep(tmp_path: Path) -> None:
    from bipedrl.experiment.run import run

    td = {}
    for h in (0.0, 0.02):
        cfg = compose(["experiment=flat_halfstep", f"terrain.height_step.height={h}",
                       "recording.mcap=false", "duration=0.6"])
        cfg.recording.progress = "off"
        run(cfg.validate(), tmp_path / str(h), in_process_writer=True)
        td[h] = pd.read_csv(tmp_path / str(h) / "steps.csv")["t_touchdown_s"].iloc[0]
    assert td[0.02] < td[0.0] - 0.05  # measured 0.458 s against 0.574 s


def test_a_block_no_foot_reaches_changes_no_number(tmp_path: Path, monkeypatch) -> None:
    """The levels of the pads and the ground of several bodies are exact: with a block 10 m
    away the metrics.csv of a run is byte-identical to the run without one."""
    import bipedrl.experiment.build as build
    from bipedrl.experiment.run import run

    cfg = compose(["experiment=flat_halfstep", "recording.mcap=false", "duration=0.3"])
    cfg.recording.progress = "off"
    run(cfg, tmp_path / "plain", in_process_writer=True)
    monkeypatch.setattr(build, "_height_step", lambda *a: Block(10.0, 11.0, -0.5, 0.5, 0.05))
    run(cfg, tmp_path / "far", in_process_writer=True)
    a, b = ((tmp_path / d / "metrics.csv").read_bytes() for d in ("plain", "far"))
    assert a == b


# ----------------------------------------------------------------------- refusals
@pytest.mark.parametrize("overrides, message", [
    (["experiment=flat_walk", "terrain.height_step.height=0.2"],
     "terrain.height_step.height=0.2: out of range; valid range [-0.1, 0.1] m"),
    (["experiment=flat_walk", "terrain.height_step.height=-0.02",
      "terrain.height_step.step=11"], "terrain.height_step.step=11: not a footstep of this "
                                      "gait; valid 1..10"),
    (["experiment=flat_halfstep", "terrain.height_step.height=0.02",
      "terrain.height_step.step=2"], "valid 1..1 (gait.kind=halfstep)"),
    (["experiment=flat_walk", "terrain.height_step.step=0"],
     "terrain.height_step.step=0: out of range"),
    (["experiment=stand", "terrain.height_step.height=0.02"], "gait=stand has no footsteps"),
    (["experiment=toy_balance", "terrain.height_step.height=0.02"], "needs plant=biped"),
    (["experiment=flat_walk", "terrain.height_step.height=nan"], "must be a finite number"),
])
def test_bad_height_steps_fail_with_one_line(overrides: list[str], message: str) -> None:
    with pytest.raises(ConfigError) as e:
        compose(overrides)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_a_height_step_of_zero_is_off_on_any_gait() -> None:
    for exp in ("stand", "flat_walk", "toy_balance"):
        assert compose([f"experiment={exp}", "terrain.height_step.step=50"]).terrain \
            .height_step.height == 0.0
