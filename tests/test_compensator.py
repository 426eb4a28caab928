"""P2 compensator (Sect. 4.2): ANFIS, AEN/TD(λ), SAM (eq. 8), learning, PI, eq. 9/10."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
import torch
from reference_kernels import (
    aen_value_grad,
    ground_moment_change,
    project_centres,
    rule_grads,
    trace_update,
)

from bipedrl.control.compensator.anfis import (
    GRADES,
    Anfis,
    eval_rules,
    partition,
)
from bipedrl.control.compensator.distribute import (
    distribute,
    distribution_matrix,
)
from bipedrl.control.compensator.garic import (
    Aen,
    GaricCompensator,
    sam_sigma,
)
from bipedrl.control.compensator.pi import PICompensator
from bipedrl.control.compensator.settings import GaricConfig, PIConfig
from bipedrl.recording.policyfile import read_state_dict, write_state_dict
from bipedrl.robot.joints import URDF_INDEX, paper_names

# ---------------------------------------------------------------- torch twins
# The learners are numpy with hand-derived gradients; these torch forms of the same networks
# are the reference their gradients are checked against (autograd).


def partition_torch(u: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """Differentiable twin of :func:`partition`: μ (…, 5) of u (…,), centres (5,)."""
    u = u[..., None]
    h = centres[1:] - centres[:-1]
    rise = (u - centres[:-1]) / h
    fall = (centres[1:] - u) / h
    mid = torch.minimum(rise[..., :-1], fall[..., 1:])
    return torch.cat([fall[..., :1], mid, rise[..., -1:]], dim=-1).clamp(0.0, 1.0)


def anfis_torch(dM, centres, consequents, s_in: float, s_out: float):
    """The ANFIS's five layers in torch: (P_dr (…, 2) N·m, normalised firing w̄ (…, 5, 5))."""
    u = dM / s_in
    mx = partition_torch(u[..., 0], centres[0])
    my = partition_torch(u[..., 1], centres[1])
    w = mx[..., :, None] * my[..., None, :]  # product t-norm
    w = w / w.sum(dim=(-2, -1), keepdim=True)  # layer 4 (identity: Σw = 1)
    return s_out * torch.einsum("...ij,oij->...o", w, consequents), w


def anfis_np_torch(net: Anfis, dM: np.ndarray) -> np.ndarray:
    """The torch twin's P_dr of a numpy :class:`Anfis` for ΔM (…, 2)."""
    P, _ = anfis_torch(torch.tensor(dM), torch.tensor(net.centres),
                       torch.tensor(net.consequents), net.input_scale, net.torque_scale)
    return P.numpy()


def aen_torch(x, A, B, C):
    """The AEN's v = B·x + C·sigmoid(A x) in torch."""
    return x @ B + torch.sigmoid(x @ A.T) @ C


# ---------------------------------------------------------------- ANFIS


def _random_centres(rng: np.random.Generator) -> np.ndarray:
    return np.sort(rng.uniform(-2.0, 2.0, 5)) + np.arange(5) * 0.1  # strictly increasing


def test_partition_sums_to_one_everywhere_including_beyond_shoulders():
    rng = np.random.default_rng(1)
    u = np.linspace(-10.0, 10.0, 4001)
    for _ in range(20):
        c = _random_centres(rng)
        mu = partition(u, c)  # (n, 5)
        assert mu.min() >= 0.0 and mu.max() <= 1.0
        np.testing.assert_allclose(mu.sum(axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(partition(c, c), np.eye(5), atol=1e-12)  # peak at own centre
        assert np.all(mu[u < c[0], 0] == 1.0) and np.all(mu[u > c[4], 4] == 1.0)  # shoulders
        assert np.count_nonzero(mu > 1e-12, axis=1).max() <= 2  # at most 2 neighbours fire
        ut = torch.tensor(u)
        np.testing.assert_allclose(partition_torch(ut, torch.tensor(c)).numpy(), mu, atol=1e-12)
    mid = partition(0.25, GRADES)  # triangular: half way between ZE and PS
    np.testing.assert_allclose(mid, [0, 0, 0.5, 0.5, 0], atol=1e-12)


def test_anfis_output_is_hand_computed_weighted_average():
    s_in, s_out = 20.0, 15.0
    net = Anfis(s_in, s_out, "zero")
    rng = np.random.default_rng(2)
    p = rng.normal(size=(2, 5, 5))
    net.consequents[:] = p
    dM = np.array([0.3 * s_in, -0.7 * s_in])
    # by hand: ux = 0.3 → ZE 0.4, PS 0.6; uy = −0.7 → NB 0.4, NS 0.6 (centres −1 −.5 0 .5 1)
    rules = {(2, 0): 0.4 * 0.4, (2, 1): 0.4 * 0.6, (3, 0): 0.6 * 0.4, (3, 1): 0.6 * 0.6}
    num = sum(w * p[:, i, j] for (i, j), w in rules.items())
    expected = s_out * num / sum(rules.values())
    np.testing.assert_allclose(anfis_np_torch(net, dM), expected, rtol=1e-12)
    np.testing.assert_allclose(net.predict_np(dM), expected, rtol=1e-12)
    _, w = anfis_torch(torch.tensor(dM), torch.tensor(net.centres),
                       torch.tensor(net.consequents), s_in, s_out)
    w = w.numpy()
    assert math.isclose(w.sum(), 1.0, abs_tol=1e-12) and math.isclose(w[3, 1], 0.36)


def test_expert_rule_base_opposes_the_moment_deviation():
    s_in, s_out = 20.0, 30.0
    net = Anfis(s_in, s_out, "expert")
    g = np.linspace(-3.0, 3.0, 61) * s_in
    dM = np.stack(np.meshgrid(g, g[::-1]), axis=-1).reshape(-1, 2)
    P = anfis_np_torch(net, dM)
    np.testing.assert_allclose(P, -s_out * np.clip(dM / s_in, -1.0, 1.0), atol=1e-12)
    np.testing.assert_allclose(np.array([net.predict_np(m) for m in dM]), P, atol=1e-12)
    assert np.all(P * dM <= 1e-12)  # never pushes the deviation further
    assert np.all(anfis_np_torch(Anfis(s_in, s_out, "zero"), dM) == 0.0)
    with pytest.raises(ValueError, match="rule_base"):
        Anfis(s_in, s_out, "clever")


def test_anfis_gradients_match_finite_differences_and_autograd():
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(15):
        c = np.stack([_random_centres(rng) for _ in range(2)])  # (2, 5)
        p = rng.normal(size=(2, 5, 5))
        ux, uy = rng.uniform(-2.5, 2.5, 2)

        def y(c_, p_, ux=ux, uy=uy):
            return np.array(eval_rules(ux, uy, c_[0].tolist(), c_[1].tolist(), p_)[0])

        _, cache = eval_rules(ux, uy, c[0].tolist(), c[1].tolist(), p)
        g_p, g_c = np.zeros((5, 5)), np.zeros((2, 2, 5))
        rule_grads(cache, g_p, g_c)
        for idx in np.ndindex(2, 5):  # antecedents, both outputs
            dc = np.zeros_like(c)
            dc[idx] = h
            fd = (y(c + dc, p) - y(c - dc, p)) / (2 * h)
            np.testing.assert_allclose(g_c[:, idx[0], idx[1]], fd, atol=1e-6)
        for idx in np.ndindex(5, 5):  # consequents: ∂y_o/∂p[o, i, j] = w_ij
            dp = np.zeros_like(p)
            dp[0][idx] = h
            fd = (y(c, p + dp)[0] - y(c, p - dp)[0]) / (2 * h)
            assert abs(g_p[idx] - fd) < 1e-6
        # autograd on the torch twin (normalised output = P_dr / torque_scale)
        tc = torch.tensor(c, requires_grad=True)
        tp = torch.tensor(p, requires_grad=True)
        out, _ = anfis_torch(torch.tensor([ux, uy]), tc, tp, 1.0, 1.0)
        for o in range(2):
            gc, gp = torch.autograd.grad(out[o], [tc, tp], retain_graph=True)
            np.testing.assert_allclose(gc.numpy(), g_c[o], atol=1e-9)
            np.testing.assert_allclose(gp.numpy()[o], g_p, atol=1e-12)


def test_projection_keeps_centres_ordered():
    c = np.array([[0.0, -1.0, 0.5, 0.4, 2.0], [1.0, 2.0, 3.0, 4.0, 5.0]])
    project_centres(c)
    assert np.all(np.diff(c, axis=1) >= 0.05 - 1e-12)
    np.testing.assert_array_equal(c[1], [1, 2, 3, 4, 5])  # ordered rows untouched


# ---------------------------------------------------------------- critic, TD(λ), SAM


def test_eligibility_trace_of_eq_5_6_on_a_known_sequence():
    gamma, lam = 0.9, 0.5
    gl = gamma * lam  # 0.45
    visits = [0, 1, 0, 0, 2]
    z = np.zeros(3)
    got = []
    for s in visits:
        trace_update(z, np.eye(3)[s], gamma, lam)  # one-hot gradient = "x = x_t" of eq. 5
        got.append(z.copy())
    e0 = [1.0, gl, 1 + gl * gl, 1 + gl * (1 + gl * gl), gl * (1 + gl * (1 + gl * gl))]
    e1 = [0.0, 1.0, gl, gl**2, gl**3]
    e2 = [0.0, 0.0, 0.0, 0.0, 1.0]
    np.testing.assert_allclose(np.array(got), np.array([e0, e1, e2]).T, rtol=1e-12)


def test_aen_gradient_matches_autograd():
    rng = np.random.default_rng(4)
    aen = Aen(3, 0.7, rng)
    aen.B[:] = rng.normal(size=4)
    aen.C[:] = rng.normal(size=5)
    x = np.append(rng.normal(size=3), 1.0)
    v, gA, gB, gC = aen_value_grad(x, aen.A, aen.B, aen.C)
    weights = [torch.tensor(a, requires_grad=True) for a in (aen.A, aen.B, aen.C)]
    vt = aen_torch(torch.tensor(x), *weights)
    tA, tB, tC = torch.autograd.grad(vt, weights)
    assert math.isclose(v, vt.item(), rel_tol=1e-12)
    assert math.isclose(aen.value(x), v, rel_tol=1e-12)
    for mine, ref in ((gA, tA), (gB, tB), (gC, tC)):
        np.testing.assert_allclose(mine, ref.numpy(), atol=1e-12)


def test_td_error_eq_4_and_critic_step_eq_7():
    cfg = GaricConfig(update_every=1, lr_actor=0.0, lr_antecedent=0.0, lr_critic=0.1, lam=0.6,
                      error_scale=[1.0, 1.0])
    comp = GaricCompensator(cfg)
    rng = np.random.default_rng(5)
    comp.aen.B[:] = rng.normal(size=4)  # a non-trivial critic
    comp.aen.C[:] = rng.normal(size=5)
    e0, e1 = np.array([0.1, -0.2]), np.array([0.3, 0.05])
    comp.step(np.zeros(2), e0, 0.0)  # first tick: R ignored, stores x(t)
    x0 = np.array([0.1, -0.2, 0.0, 1.0])
    x1 = np.array([0.3, 0.05, 1.0, 1.0])  # R(t) = 1 enters as input of the next state
    v0 = comp.aen.value(x0)
    v1 = comp.aen.value(x1)
    B_before = comp.aen.B.copy()
    comp.step(np.zeros(2), e1, 1.0)
    R_hat = 1.0 + 0.9 * v1 - v0  # eq. 4
    assert math.isclose(comp.R_hat, R_hat, rel_tol=1e-12)
    # first trace of the direct links is ∂v/∂B = x(t): ΔB = β R̂ x(t)
    np.testing.assert_allclose(comp.aen.B - B_before, 0.1 * R_hat * x0, atol=1e-12)
    assert math.isclose(comp.v, comp.aen.value(x1), rel_tol=1e-12)
    assert math.isclose(comp.sigma, cfg.sigma_scale * (1 - math.exp(-abs(R_hat))))


def test_sam_sigma_eq_8_and_sampling_std():
    assert sam_sigma(0.0, 5.0) == 0.0
    for r in (-2.0, -0.3, 0.4, 3.0):
        assert math.isclose(sam_sigma(r, 5.0), 5.0 * (1 - math.exp(-abs(r))))
    assert sam_sigma(1e6, 5.0) <= 5.0
    # frozen learner (zero learning constants, v ≡ 0): R ≡ 1 gives R̂ ≡ 1 and σ = σs(1 − 1/e)
    cfg = GaricConfig(update_every=1, lr_critic=0.0, lr_actor=0.0, lr_antecedent=0.0,
                      sigma_scale=2.0)
    comp = GaricCompensator(cfg, seed=7)
    dM = np.array([3.0, -1.0])
    devs = []
    for _ in range(4000):
        P = comp.step(dM, np.zeros(2), 1.0)
        devs.append(P - comp.mu)
    devs = np.array(devs[1:])  # the first step of an episode does not explore
    sigma = 2.0 * (1 - math.exp(-1.0))
    assert math.isclose(comp.sigma, sigma, rel_tol=1e-12)
    np.testing.assert_allclose(devs.std(axis=0), sigma, rtol=0.05)
    np.testing.assert_allclose(devs.mean(axis=0), 0.0, atol=0.05)
    np.testing.assert_allclose(comp.mu, comp.recommended(dM), rtol=1e-12)


def test_no_learning_and_no_exploration_when_learn_is_false():
    comp = GaricCompensator(GaricConfig(update_every=1))
    before = comp.state_dict()
    rng = np.random.default_rng(8)
    for _ in range(50):
        dM = rng.normal(0, 20, 2)
        P = comp.step(dM, rng.normal(0, 0.05, 2), float(rng.random() < 0.5), learn=False)
        np.testing.assert_allclose(P, comp.recommended(dM), rtol=1e-12)
        assert comp.sigma == 0.0
    after = comp.state_dict()
    for k in ("anfis.centres", "anfis.consequents", "aen.A", "aen.B", "aen.C"):
        np.testing.assert_array_equal(before[k], after[k])


# ---------------------------------------------------------------- determinism, saving


def _drive(comp, n, seed=0, reset_every=0):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        if reset_every and k and k % reset_every == 0:
            comp.reset_episode()
        dM = rng.normal(0, 15, 2)
        out.append(comp.step(dM, np.abs(rng.normal(0, 0.05, 2)), float(abs(dM[0]) > 15)))
    return np.array(out)


def test_same_seed_same_sequence_other_seed_differs():
    a = _drive(GaricCompensator(GaricConfig(update_every=2), seed=3), 300)
    b = _drive(GaricCompensator(GaricConfig(update_every=2), seed=3), 300)
    c = _drive(GaricCompensator(GaricConfig(update_every=2), seed=4), 300)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_state_dict_round_trip_resumes_identically(tmp_path):
    cfg = GaricConfig(update_every=3)
    comp = GaricCompensator(cfg, seed=11)
    _drive(comp, 500, seed=1, reset_every=200)  # mid-interval, traces non-zero
    path = tmp_path / "policy.pt"
    write_state_dict(path, comp.state_dict())
    fresh = GaricCompensator(GaricConfig(update_every=3), seed=999)  # other seed on purpose
    fresh.load_state_dict(read_state_dict(path))
    via_torch = GaricCompensator(GaricConfig(update_every=3), seed=998)
    via_torch.load_state_dict(torch.load(path))  # a torch file: default weights_only=True
    ours = _drive(comp, 400, seed=2, reset_every=150)
    np.testing.assert_array_equal(ours, _drive(fresh, 400, seed=2, reset_every=150))
    np.testing.assert_array_equal(ours, _drive(via_torch, 400, seed=2, reset_every=150))
    assert fresh.R_hat == comp.R_hat and fresh.sigma == comp.sigma and fresh.v == comp.v
    with pytest.raises(ValueError, match="error_scale"):
        GaricCompensator(GaricConfig(error_scale=[1.0, 1.0, 1.0])).load_state_dict(
            comp.state_dict(), strict=False)


def test_reset_episode_clears_traces_keeps_weights():
    comp = GaricCompensator(GaricConfig(update_every=1))
    _drive(comp, 300)
    sd = comp.state_dict()
    assert np.abs(sd["z_B"]).sum() > 0
    comp.reset_episode()
    sd2 = comp.state_dict()
    for k in ("z_A", "z_B", "z_C", "z_p", "z_c"):
        assert np.abs(sd2[k]).sum() == 0
    for k in ("anfis.centres", "anfis.consequents", "aen.A", "aen.B", "aen.C"):
        np.testing.assert_array_equal(sd[k], sd2[k])


def test_config_validation_names_the_key():
    with pytest.raises(ValueError, match="gamma"):
        GaricConfig(gamma=1.5)
    with pytest.raises(ValueError, match="update_every"):
        GaricConfig(update_every=0)
    with pytest.raises(ValueError, match="rule_base"):
        GaricConfig(rule_base="fuzzy")
    with pytest.raises(ValueError, match="torque_scale"):
        GaricConfig(torque_scale=0.0)
    with pytest.raises(ValueError, match="ki"):
        PIConfig(ki=-1.0)


# ---------------------------------------------------------------- learning on a toy plant

D_TOY = np.array([3.0, -2.0])  # N·m, unknown constant disturbance moment (a slope)
B_TOY = 0.8  # effectiveness of P_dr on ΔM (unknown to the learner)
KAPPA = 0.2  # first-order lag per control step
NOISE = 0.7  # N·m per step, random fluctuation (gait, sensors)
LIMIT = 2.0  # N·m, R = 1 when |ΔM| exceeds it on either axis


def _toy_episode(comp, rng, T=200, learn=True):
    """ΔM ← ΔM + κ(d + b·P_dr − ΔM) + noise; e = ΔM (the only 'tracking error' here)."""
    m, P = np.zeros(2), np.zeros(2)
    err, sig, pen = [], [], []
    comp.reset_episode()
    for _ in range(T):
        m = m + KAPPA * (D_TOY + B_TOY * P - m) + NOISE * rng.standard_normal(2)
        R = float(np.max(np.abs(m)) > LIMIT)
        P = comp.step(m, m, R, learn=learn)
        err.append(np.abs(m).mean())
        sig.append(comp.sigma)
        pen.append(R)
    return np.mean(err), np.mean(sig), np.mean(pen)


@pytest.mark.parametrize("seed", [0, 1])
def test_learner_from_zero_rule_base_removes_most_of_a_constant_disturbance(seed):
    cfg = GaricConfig(rule_base="zero", input_scale=10.0, torque_scale=10.0, sigma_scale=4.0,
                      error_scale=[5.0, 5.0], update_every=5)
    comp = GaricCompensator(cfg, seed=seed)
    rng = np.random.default_rng(100 + seed)
    greedy_before = _toy_episode(comp, np.random.default_rng(50), learn=False)[0]
    curve = np.array([_toy_episode(comp, rng) for _ in range(30)])  # (episode, [err, σ, R])
    greedy_after = _toy_episode(comp, np.random.default_rng(50), learn=False)[0]
    err, sig, pen = curve.T
    assert err[-5:].mean() <= 0.5 * err[0]
    assert sig[-5:].mean() < 0.6 * sig[0]  # σ shrinks as the penalty becomes predictable
    assert pen[-5:].mean() < 0.5 * pen[0]
    assert greedy_after <= 0.5 * greedy_before
    assert np.all(np.diff(comp.anfis.centres, axis=1) > 0)  # still ordered
    P0 = comp.recommended(np.zeros(2))
    assert P0[0] < 0 < P0[1]  # learnt to oppose d (−d/b = (−3.75, 2.5))


# ---------------------------------------------------------------- PI baseline


def test_pi_removes_a_constant_offset_and_does_not_wind_up():
    pi = PICompensator(PIConfig(kp=0.5, ki=20.0, p_max=40.0), dt=0.001)
    m, P = np.zeros(2), np.zeros(2)
    for _ in range(5000):  # 5 s at 1 kHz
        m = m + 0.05 * (D_TOY + B_TOY * P - m)
        P = pi.step(m, None, 0.0)
    assert np.max(np.abs(m)) < 1e-3 * np.max(np.abs(D_TOY))
    np.testing.assert_allclose(P, -D_TOY / B_TOY, rtol=1e-3)
    # state_dict round trip, then reset
    pi2 = PICompensator(PIConfig(kp=0.5, ki=20.0))
    buf = io.BytesIO()
    torch.save({k: torch.tensor(v) for k, v in pi.state_dict().items()}, buf)
    buf.seek(0)
    pi2.load_state_dict(torch.load(buf))  # tensors load as they did from the torch module
    np.testing.assert_array_equal(pi.step(m), pi2.step(m))
    pi.reset_episode()
    np.testing.assert_allclose(pi.step(np.zeros(2)), 0.0)
    # unreachable offset: the integral term saturates at p_max instead of growing without bound
    sat = PICompensator(PIConfig(kp=0.0, ki=50.0, p_max=10.0))
    for _ in range(10000):
        P = sat.step(np.array([100.0, -100.0]))
    np.testing.assert_allclose(P, [-10.0, 10.0])
    np.testing.assert_allclose(sat.step(np.array([-1.0, 1.0])), [-9.95, 9.95])  # recovers at once


# ---------------------------------------------------------------- eq. 9, eq. 10


def _paper(support: str, number: int) -> int:
    return URDF_INDEX[paper_names(support)[number - 1]]


@pytest.mark.parametrize("support", ["left", "right"])
def test_eq9_ankle_only_on_the_support_leg(support):
    P = np.array([4.0, -7.0])
    tau = distribute(P, "ankle", support)
    assert tau.shape == (18,)
    assert tau[_paper(support, 1)] == -P[0] and tau[_paper(support, 2)] == -P[1]
    assert np.count_nonzero(tau) == 2
    np.testing.assert_allclose(ground_moment_change(tau, "ankle", support), P)


@pytest.mark.parametrize("support", ["left", "right"])
def test_eq10_one_third_to_ankle_hip_waist(support):
    P = np.array([6.0, -9.0])
    tau = distribute(P, "ankle_hip_waist", support)
    for j in (1, 6):  # leg joints about x
        assert math.isclose(tau[_paper(support, j)], -P[0] / 3)
    for j in (2, 4):  # leg joints about y
        assert math.isclose(tau[_paper(support, j)], -P[1] / 3)
    assert math.isclose(tau[_paper(support, 14)], P[0] / 3)  # waist roll
    assert math.isclose(tau[_paper(support, 13)], P[1] / 3)  # waist pitch
    assert np.count_nonzero(tau) == 6
    assert math.isclose(np.abs(tau[[_paper(support, j) for j in (1, 6, 14)]]).sum(), abs(P[0]))
    assert math.isclose(np.abs(tau[[_paper(support, j) for j in (2, 4, 13)]]).sum(), abs(P[1]))
    swing = [_paper(support, j) for j in range(7, 13)]
    assert np.all(tau[swing] == 0)
    np.testing.assert_allclose(ground_moment_change(tau, "ankle_hip_waist", support), P)


@pytest.mark.parametrize("mode", ["ankle", "ankle_hip_waist"])
def test_double_support_uses_both_legs_half_each(mode):
    P = np.array([6.0, -9.0])
    tau = distribute(P, mode, "double")
    single = distribute(P, mode, "left")
    for kind in ("ankle_roll", "ankle_pitch", "hip_roll", "hip_pitch"):
        left, right = tau[URDF_INDEX[f"left_{kind}"]], tau[URDF_INDEX[f"right_{kind}"]]
        assert left == right and math.isclose(left, single[URDF_INDEX[f"left_{kind}"]] / 2)
    for kind in ("waist_roll", "waist_pitch"):
        assert tau[URDF_INDEX[kind]] == single[URDF_INDEX[kind]]
    np.testing.assert_allclose(ground_moment_change(tau, mode, "double"), P)
    assert np.all(distribute(P, mode, "none") == 0)


def test_distribution_is_linear_and_validates():
    D = distribution_matrix("ankle_hip_waist", "right")
    assert not D.flags.writeable
    P1, P2 = np.array([1.0, 2.0]), np.array([-3.0, 0.5])
    np.testing.assert_allclose(distribute(P1 + 2 * P2, "ankle_hip_waist", "right"),
                               distribute(P1, "ankle_hip_waist", "right")
                               + 2 * distribute(P2, "ankle_hip_waist", "right"))
    with pytest.raises(ValueError, match="mode"):
        distribute(P1, "knee", "left")
    with pytest.raises(ValueError, match="support"):
        distribute(P1, "ankle", "both")
