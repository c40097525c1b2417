"""The trust-parameter fit: agrees with scipy's L-BFGS-B, respects bounds, recovers mean trust."""

import numpy as np
import pytest

from trustgame.engine import trust
from trustgame.engine.config import TrustBounds

B = TrustBounds()


def synthetic(rng, k, theta):
    ns = np.concatenate([[0], np.cumsum(rng.integers(0, 2, k - 1))]).astype(float)
    nf = np.arange(k) - ns
    t = rng.beta(theta[0] + theta[2] * ns, theta[1] + theta[3] * nf)
    return np.clip(np.rint(t * 50) / 50, 0.01, 0.99), ns, nf


@pytest.mark.parametrize("seed", range(12))
def test_fit_matches_scipy_lbfgsb_optimum(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 42))
    t, ns, nf = synthetic(rng, k, rng.uniform([5, 5, 2, 2], [120, 120, 40, 40]))
    start = trust.initial_guess(t[:1])
    ours = trust.fit(start, t[None], ns[None], nf[None], B)
    ref = trust.fit_scipy(start[0], t, ns, nf, B)
    ll_ours = trust.log_likelihood(ours, t[None], ns[None], nf[None])[0]
    ll_ref = trust.log_likelihood(ref[None], t[None], ns[None], nf[None])[0]
    assert ll_ours >= ll_ref - 1e-6
    assert np.all(ours >= np.array(B.lower())) and np.all(ours <= np.array(B.upper()))


def test_fit_recovers_mean_trust_of_synthetic_data():
    rng = np.random.default_rng(5)
    theta = np.array([40.0, 25.0, 8.0, 12.0])
    t, ns, nf = synthetic(rng, 41, theta)
    est = trust.fit(trust.initial_guess(t[:1]), t[None], ns[None], nf[None], B)[0]
    true_mean = trust.beta_mean(theta, ns, nf)
    est_mean = trust.beta_mean(est, ns, nf)
    assert np.abs(est_mean - true_mean).mean() < 0.05
    assert abs(est_mean.mean() - t.mean()) < 0.03


def test_warm_start_gives_the_same_optimum_and_batch_rows_are_independent():
    rng = np.random.default_rng(9)
    rows = [synthetic(rng, 30, np.array([30.0, 20.0, 10.0, 15.0])) for _ in range(4)]
    t, ns, nf = (np.stack([r[i] for r in rows]) for i in range(3))
    cold = trust.fit(trust.initial_guess(t[:, 0]), t, ns, nf, B)
    warm = trust.fit(cold * 1.05, t, ns, nf, B)
    assert trust.log_likelihood(warm, t, ns, nf) == pytest.approx(trust.log_likelihood(cold, t, ns, nf), abs=1e-6)
    for i in range(4):
        alone = trust.fit(trust.initial_guess(t[i : i + 1, 0]), t[i : i + 1], ns[i : i + 1], nf[i : i + 1], B)
        assert np.array_equal(alone[0], cold[i])


def test_single_rating_hits_the_bounds_not_infinity():
    # One rating: the likelihood grows with the concentration, so the box must stop it.
    est = trust.fit(trust.initial_guess([0.5]), np.array([[0.5]]), np.zeros((1, 1)), np.zeros((1, 1)), B)[0]
    assert max(est[0], est[1]) == pytest.approx(500.0)
    assert trust.beta_mean(est, 0, 0) == pytest.approx(0.5, abs=1e-3)


@pytest.mark.parametrize("seed", range(4))
def test_warm_started_refits_along_a_mission_stay_at_the_optimum(seed):
    """The agent's real use: one new rating per site, refit from the previous estimate."""
    rng = np.random.default_rng(100 + seed)
    t, ns, nf = synthetic(rng, 41, rng.uniform([5, 5, 2, 2], [150, 150, 40, 40]))
    theta = trust.initial_guess(t[:1])
    for k in range(1, 42):
        theta = trust.fit(theta, t[None, :k], ns[None, :k], nf[None, :k], B)
        if k in (2, 5, 10, 20, 41):
            ref = trust.fit_scipy(trust.initial_guess(t[:1])[0], t[:k], ns[:k], nf[:k], B)
            ll = trust.log_likelihood(theta, t[None, :k], ns[None, :k], nf[None, :k])[0]
            ll_ref = trust.log_likelihood(ref[None], t[None, :k], ns[None, :k], nf[None, :k])[0]
            assert ll >= ll_ref - 1e-6, (k, ll, ll_ref)
