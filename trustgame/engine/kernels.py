"""The engine's inner loops, written once and run two ways: compiled (numba) for batches, plain Python
for the single participant the game drives.

Why compiled: a mission costs about N³/6 ≈ 11 000 planner cells and, per site, a 4-parameter Newton fit
over up to 41 ratings. numpy pays a pass over memory (and a Python call) per arithmetic operation, which
made the batch simulator ~20× slower than its arithmetic; compiled, these loops do the same operations
in registers. Why not compiled everywhere: the live game needs one recommendation per site and must not
pay numba's import (~0.5 s, ~90 MB of memory per process) or a first-run compilation, so
:class:`~trustgame.engine.agents.Agent` runs the very same functions in the interpreter.

Both ways give the same bits. The functions use only IEEE-754 basic operations (+ − × ÷, √, comparisons)
and ``math.log``, and numba is never allowed fast-math: no reassociation, no fused multiply-add, so the
compiled code performs exactly the interpreted operations (tested, like batch = single). Every function
treats each row on its own, so a row also gives the same bits alone or inside any batch.

They are compiled with numba's ``error_model="numpy"``: a division does not test its divisor for zero
(which would raise ``ZeroDivisionError`` as the interpreter does) but follows IEEE-754. No kernel divides
by zero (every divisor is positive by construction), so the results are the same; without the test the
compiler can vectorise loops of divisions (the planner's τ), which made the planner ~30 % and the fit
~14 % faster.

:func:`compiled` builds the numba versions on first use; they are cached on disk (``cache=True``) so
later processes load them instead of compiling.
"""

from __future__ import annotations

import functools
import math
import types
from collections.abc import Callable
from typing import Any, TypeAlias

import numpy as np

FloatVec: TypeAlias = np.ndarray | list[float]
"""One row of floats: a float64 array when compiled, a list when interpreted (the interpreter indexes lists
several times faster than numpy scalars)."""
FloatRows: TypeAlias = np.ndarray | list[list[float]]
"""(R, n) floats, the same two ways."""
Sweep: TypeAlias = Callable[[FloatVec, FloatVec, FloatVec, FloatVec, FloatVec, int, int, np.ndarray, np.ndarray],
                            float]

_KERNELS: dict[str, dict[str, Any]] = {
    "_lgamma_digamma_trigamma": {"inline": "always"},
    "_sweep_derivs": {},
    "_sweep_value": {},
    "_sweep_all": {},
    "_newton_step": {},
    "fit_rows": {},
    "plan_tail": {},
    "_q_no_robot": {"inline": "always"},
    "irl_update_rows": {},
    "posterior_means": {},
    "_mul32": {"inline": "always"},
    "_h32": {"inline": "always"},
    "_uniform": {},
    "_normal": {},
    "_gamma": {},
    "stream_keys_rows": {},
    "normal_rows": {},
    "human_rate_rows": {},
    "human_choose_rows": {},
}
"""The functions :func:`compiled` compiles (callees before callers), with their numba options."""
_NJIT: dict[str, Any] = {"nogil": True, "error_model": "numpy"}
"""Options of every kernel: never fast-math (see the module's docstring)."""


@functools.cache
def compiled() -> types.SimpleNamespace:
    """The numba-compiled kernels (imports numba; compiles or loads the on-disk cache on first call)."""
    import numba

    namespace = dict(globals())  # the compiled functions call each other through this copy of the module
    for name, options in _KERNELS.items():
        fn = globals()[name]
        clone = types.FunctionType(fn.__code__, namespace, fn.__name__, fn.__defaults__, fn.__closure__)
        clone.__qualname__, clone.__module__ = name, fn.__module__  # unique: the disk cache is keyed by it
        try:
            namespace[name] = numba.njit(cache=True, **_NJIT, **options)(clone)
        except RuntimeError:  # no writable cache location (read-only install, no home): compile per process
            namespace[name] = numba.njit(cache=False, **_NJIT, **options)(clone)
    return types.SimpleNamespace(**{name: namespace[name] for name in _KERNELS})


def plan_tail(m: int, alpha: np.ndarray, beta: np.ndarray, ws: np.ndarray, wf: np.ndarray, base: np.ndarray,
              dl0: np.ndarray, dl1: np.ndarray, g0: np.ndarray, g1: np.ndarray, gamma: float, v0: np.ndarray,
              v1: np.ndarray) -> None:
    """Backward pass of the planner over stages M−1..1 for every row; writes V(1, 0), V(1, 1).

    Per cell, exactly the operations of the vectorised formulation in ``planner``:
    τ = (α' + k·w_s) / ((α' + β' + k·(w_s − w_f)) + s·w_f), ΔV = V(s+1, k+1) − V(s+1, k),
    V(s, k) = (V(s+1, k)·γ + base) + max(τ·δ₀ + γg₀·ΔV, τ·δ₁ + γg₁·ΔV).
    ``g0``/``g1`` are already multiplied by γ.
    """
    rows = alpha.shape[0]
    v = np.zeros(m + 1)
    num = np.empty(m)
    den = np.empty(m)
    tau = np.empty(m)
    for r in range(rows):
        a, w_s, w_f = alpha[r], ws[r], wf[r]
        ab = alpha[r] + beta[r]
        dw = w_s - w_f
        for k in range(m):
            num[k] = a + k * w_s
            den[k] = ab + k * dw
            v[k] = 0.0
        v[m] = 0.0
        b, d0, d1, gg0, gg1 = base[r], dl0[r], dl1[r], g0[r], g1[r]
        for s in range(m - 1, 0, -1):
            s_wf = s * w_f
            for k in range(s + 1):  # the divisions alone first: this loop pipelines, the update below cannot
                tau[k] = num[k] / (den[k] + s_wf)
            for k in range(s + 1):
                t = tau[k]
                dv = v[k + 1] - v[k]
                x0 = t * d0 + gg0 * dv
                x1 = t * d1 + gg1 * dv
                v[k] = v[k] * gamma + b + (x0 if x0 >= x1 else x1)
        v0[r] = v[0]
        v1[r] = v[1]


_LOG_2PI_HALF = 0.5 * math.log(2.0 * math.pi)
_SHIFT = 8.0
"""Arguments below this are shifted up by the recurrences first; the asymptotic series are then accurate to
~1e-15 (ψ, ln Γ) and ~1e-13 relative (ψ₁)."""


def _lgamma_digamma_trigamma(x: float, need_lg: bool, need_derivs: bool) -> tuple[float, float, float]:
    """(ln Γ(x), ψ(x), ψ₁(x)) for x > 0 from one logarithm (two when x < 8): recurrences up to x ≥ 8, then
    the Stirling / asymptotic series, all sharing 1/x. Parts not asked for are returned as 0."""
    lg_shift = 0.0
    psi_shift = 0.0
    tri_shift = 0.0
    if x < _SHIFT:
        prod = 1.0
        while x < _SHIFT:
            inv = 1.0 / x
            psi_shift -= inv
            tri_shift += inv * inv
            prod *= x
            x += 1.0
        lg_shift = -math.log(prod) if need_lg else 0.0
    lx = math.log(x)
    inv = 1.0 / x
    z = inv * inv
    lg = psi = tri = 0.0
    if need_lg:
        lg = (x - 0.5) * lx - x + _LOG_2PI_HALF + inv * (
            1.0 / 12 - z * (1.0 / 360 - z * (1.0 / 1260 - z * (1.0 / 1680 - z * (1.0 / 1188 - z * (691.0 / 360360))))))
    if need_derivs:
        psi = lx - 0.5 * inv - z * (
            1.0 / 12 - z * (1.0 / 120 - z * (1.0 / 252 - z * (1.0 / 240 - z * (1.0 / 132 - z * (691.0 / 32760))))))
        tri = inv + 0.5 * z + inv * z * (
            1.0 / 6 - z * (1.0 / 30 - z * (1.0 / 42 - z * (1.0 / 30 - z * (5.0 / 66 - z * (691.0 / 2730))))))
    return lg + lg_shift, psi + psi_shift, tri + tri_shift


def _make_sweep(need_f: bool, need_derivs: bool) -> Sweep:
    """A sweep specialised to what it computes (the flags are constants to the compiler)."""

    def sweep(th: FloatVec, lt: FloatVec, l1t: FloatVec, ns: FloatVec, nf: FloatVec, k_from: int, k_to: int,
              g: np.ndarray, h: np.ndarray) -> float:
        """−ℓ over ratings ``k_from``..``k_to − 1`` of one row at θ (if ``need_f``, else 0), with its gradient
        ``g`` (4) and Hessian ``h`` (4×4) written in place (if ``need_derivs``). A Newton step needs only the
        derivatives; −ℓ (the ln Γ terms) only when a step has to be checked.

        α_k = α₀ + w_s·n_s changes only at a success and β_k only at a failure, so ln Γ, ψ and ψ₁ of the side
        that did not change are reused from the previous rating: two evaluations per rating instead of three.
        """
        a0, b0, w_s, w_f = th[0], th[1], th[2], th[3]
        f = 0.0
        g0 = g1 = g2 = g3 = 0.0
        haa = hbb = hab = haa_s = hbb_f = hab_s = hab_f = haa_ss = hbb_ff = hab_sf = 0.0
        s_prev = f_prev = -1.0
        lga = pa = ta = lgb = pb = tb = 0.0
        for k in range(k_from, k_to):
            s, fl = ns[k], nf[k]
            a = a0 + w_s * s
            b = b0 + w_f * fl
            c = a + b
            if s != s_prev:
                lga, pa, ta = _lgamma_digamma_trigamma(a, need_f, need_derivs)
                s_prev = s
            if fl != f_prev:
                lgb, pb, tb = _lgamma_digamma_trigamma(b, need_f, need_derivs)
                f_prev = fl
            lgc, pc, tc = _lgamma_digamma_trigamma(c, need_f, need_derivs)
            if need_f:
                f += lga + lgb - lgc - (a - 1.0) * lt[k] - (b - 1.0) * l1t[k]
            if not need_derivs:
                continue
            da = lt[k] - pa + pc
            db = l1t[k] - pb + pc
            g0 -= da
            g1 -= db
            g2 -= s * da
            g3 -= fl * db
            xa = ta - tc
            xb = tb - tc
            xc = -tc
            haa += xa
            hbb += xb
            hab += xc
            haa_s += s * xa
            hbb_f += fl * xb
            hab_s += s * xc
            hab_f += fl * xc
            haa_ss += s * s * xa
            hbb_ff += fl * fl * xb
            hab_sf += s * fl * xc
        if not need_derivs:
            return f
        g[0], g[1], g[2], g[3] = g0, g1, g2, g3
        h[0, 0], h[1, 1], h[2, 2], h[3, 3] = haa, hbb, haa_ss, hbb_ff
        h[0, 1] = h[1, 0] = hab
        h[0, 2] = h[2, 0] = haa_s
        h[0, 3] = h[3, 0] = hab_f
        h[1, 2] = h[2, 1] = hab_s
        h[1, 3] = h[3, 1] = hbb_f
        h[2, 3] = h[3, 2] = hab_sf
        return f

    return sweep


_sweep_derivs = _make_sweep(False, True)
_sweep_value = _make_sweep(True, False)
_sweep_all = _make_sweep(True, True)


def _newton_step(th: FloatVec, g: np.ndarray, h: np.ndarray, lo: FloatVec, hi: FloatVec, step: np.ndarray,
                 m: np.ndarray) -> float:
    """Projected Newton step on the free components (a component on a bound with the gradient pushing it
    out is held: its row and column of H become the identity's, its step 0); returns the Newton decrement
    g·H⁻¹·g over the free components. ``m`` is 4×4 scratch for the Cholesky factor."""
    big = 0.0
    for i in range(4):
        step[i] = 0.0 if (th[i] <= lo[i] and g[i] > 0.0) or (th[i] >= hi[i] and g[i] < 0.0) else 1.0  # free?
        if step[i] == 1.0:
            big = max(big, abs(h[i, i]))
    ridge = 1e-10 * big + 1e-12  # H is positive semi-definite (−ℓ is convex): a tiny ridge makes it definite
    for i in range(4):
        for j in range(4):
            m[i, j] = h[i, j] if step[i] == 1.0 and step[j] == 1.0 else (1.0 if i == j else 0.0)
        if step[i] == 1.0:
            m[i, i] += ridge
    for p in range(4):  # Cholesky, lower triangle in place
        d = m[p, p]
        for q in range(p):
            d -= m[p, q] * m[p, q]
        d = math.sqrt(d) if d > ridge else math.sqrt(ridge)
        m[p, p] = d
        for r in range(p + 1, 4):
            e = m[r, p]
            for q in range(p):
                e -= m[r, q] * m[p, q]
            m[r, p] = e / d
    for p in range(4):  # forward: L·y = −g (free components; held ones give y = 0)
        e = -g[p] if step[p] == 1.0 else 0.0
        for q in range(p):
            e -= m[p, q] * step[q]
        step[p] = e / m[p, p]  # from here on step[:p + 1] holds y
    dec = 0.0
    for p in range(3, -1, -1):  # backward: Lᵀ·x = y
        e = step[p]
        for q in range(p + 1, 4):
            e -= m[q, p] * step[q]
        step[p] = e / m[p, p]
    for p in range(4):
        dec -= g[p] * step[p]  # held components have a zero step
    return dec


def fit_rows(theta: FloatRows, lt: FloatRows, l1t: FloatRows, ns: FloatRows, nf: FloatRows, k_used: int,
             lo: FloatVec, hi: FloatVec, max_iter: int, dec_tol: float, full_dec: float, model_g: FloatRows,
             model_h: np.ndarray | list[list[list[float]]], have_model: bool, sweeps: np.ndarray | list[int]) -> None:
    """Maximum-likelihood θ for every row (in place), by projected Newton from the given θ.

    Each iteration evaluates the gradient and Hessian of −ℓ in one pass over the ratings and takes the
    Newton step on the free components, projected onto the box. Below the decrement ``full_dec`` (the
    quadratic region of this convex problem) an unclipped step is taken as it is; otherwise −ℓ is
    evaluated too and the step halved until it lowers −ℓ enough (Armijo). Stops once the Newton decrement
    is below ``dec_tol``, after taking that last, tiny step.

    Warm start across refits: on return ``model_g``/``model_h`` hold the gradient (linearised) and Hessian of
    −ℓ at the returned θ. When the next refit only adds the rating ``k_used − 1`` (``have_model``), adding
    that rating's terms gives the Newton step from the old θ without a pass over the old ratings; it is
    taken unchecked when its decrement is below ``full_dec``, saving one pass per site.
    ``sweeps[r]`` counts the passes over the ratings (a cost measure).
    """
    g = np.empty(4)
    h = np.empty((4, 4))
    gk = np.empty(4)
    hk = np.empty((4, 4))
    step = np.empty(4)
    cand = np.empty(4)
    prev_g = np.empty(4)
    chol = np.empty((4, 4))
    for r in range(len(theta)):
        th = theta[r]
        for i in range(4):
            th[i] = min(max(th[i], lo[i]), hi[i])
        n_sw = 0
        if have_model:
            _sweep_derivs(th, lt[r], l1t[r], ns[r], nf[r], k_used - 1, k_used, gk, hk)
            for i in range(4):
                g[i] = model_g[r][i] + gk[i]
                for j in range(4):
                    h[i, j] = model_h[r][i][j] + hk[i, j]
            if _newton_step(th, g, h, lo, hi, step, chol) <= full_dec:
                for i in range(4):
                    th[i] = min(max(th[i] + step[i], lo[i]), hi[i])
        _sweep_derivs(th, lt[r], l1t[r], ns[r], nf[r], 0, k_used, g, h)
        n_sw += 1
        f = 0.0
        f_known = False
        for _ in range(max_iter):
            dec = _newton_step(th, g, h, lo, hi, step, chol)
            if dec <= dec_tol:
                break
            if dec <= full_dec:  # the quadratic region: the full step is taken unchecked unless it is clipped
                clipped = False
                for i in range(4):
                    cand[i] = min(max(th[i] + step[i], lo[i]), hi[i])
                    clipped = clipped or cand[i] != th[i] + step[i]
                if not clipped:
                    for i in range(4):
                        th[i] = cand[i]
                    _sweep_derivs(th, lt[r], l1t[r], ns[r], nf[r], 0, k_used, g, h)
                    n_sw += 1
                    f_known = False
                    continue
            if not f_known:  # this step will be checked: −ℓ at its start
                f = _sweep_value(th, lt[r], l1t[r], ns[r], nf[r], 0, k_used, g, h)
                f_known = True
            for i in range(4):
                prev_g[i] = g[i]
            scale = 1.0
            accepted = False
            for _ls in range(40):
                slope = 0.0
                for i in range(4):
                    cand[i] = min(max(th[i] + scale * step[i], lo[i]), hi[i])
                    slope += prev_g[i] * (cand[i] - th[i])
                fc = _sweep_all(cand, lt[r], l1t[r], ns[r], nf[r], 0, k_used, g, h)
                n_sw += 1
                if fc <= f + 1e-4 * slope + 1e-13 * (1.0 + abs(f)):
                    accepted = True
                    break
                scale *= 0.5
            if not accepted:  # no progress possible at this precision: stay (g, h are of the last candidate)
                for i in range(4):
                    step[i] = 0.0
                _sweep_derivs(th, lt[r], l1t[r], ns[r], nf[r], 0, k_used, g, h)
                n_sw += 1
                break
            for i in range(4):
                th[i] = cand[i]
            f = fc
        # the last, tiny step; then the linear model of the gradient at the new θ for the next refit
        for i in range(4):
            cand[i] = min(max(th[i] + step[i], lo[i]), hi[i])
            step[i] = cand[i] - th[i]
        for i in range(4):
            acc = g[i]
            for j in range(4):
                acc += h[i, j] * step[j]
                model_h[r][i][j] = h[i, j]
            model_g[r][i] = acc
            th[i] = cand[i]
        sweeps[r] += n_sw


def _q_no_robot(x: float) -> float:
    """q₀ = 1 / (1 + eˣ) without overflow for any logit x."""
    if x > 0.0:
        e = math.exp(-x)
        return e / (1.0 + e)
    return 1.0 / (1.0 + math.exp(x))


def irl_update_rows(post: FloatRows, grid: FloatVec, d: FloatVec, rec: np.ndarray | list[int],
                    act: np.ndarray | list[int], tau: FloatVec, learns: np.ndarray | list[bool], kappa: float,
                    hl: float, tc: float, scratch: FloatVec) -> None:
    """One Bayesian IRL update of every learning row's posterior over the grid (probabilities, in place).

    L(w) = τ + (1 − τ)·q_{aʰ}(w) if aʰ = aʳ, else (1 − τ)·q_{aʰ}(w), with q from the disuse model at the
    site's d; b ← b·L / Σ b·L. If every b·L underflows (a rationality κ so large that q is 0 wherever the
    posterior has mass), the update is redone in log space.
    """
    n = len(grid)
    for r in range(len(post)):
        if not learns[r]:
            continue
        t, b = tau[r], post[r]
        follow = t if act[r] == rec[r] else 0.0
        total = 0.0
        for j in range(n):
            x = kappa * (grid[j] * hl * d[r] - (1.0 - grid[j]) * tc)
            q_act = _q_no_robot(x if act[r] == 0 else -x)  # q₁(x) = q₀(−x): never 1 − q₀, which cancels to 0
            scratch[j] = b[j] * (follow + (1.0 - t) * q_act)
            total += scratch[j]
        if total > 0.0:
            for j in range(n):
                b[j] = scratch[j] / total
            continue
        top = -math.inf  # log space: log b + log L, with log q = −softplus(±x)
        for j in range(n):
            x = kappa * (grid[j] * hl * d[r] - (1.0 - grid[j]) * tc)
            y = x if act[r] == 0 else -x  # log q_act = −softplus(y)
            softplus = max(y, 0.0) + math.log1p(math.exp(-abs(y)))
            ll = math.log1p(-t) - softplus
            if follow > 0.0:
                ll = max(ll, math.log(t)) + math.log1p(math.exp(-abs(ll - math.log(t))))
            scratch[j] = math.log(b[j]) + ll if b[j] > 0.0 else -math.inf
            top = max(top, scratch[j])
        total = 0.0
        for j in range(n):
            scratch[j] = math.exp(scratch[j] - top) if scratch[j] > -math.inf else 0.0
            total += scratch[j]
        for j in range(n):
            b[j] = scratch[j] / total


def posterior_means(post: FloatRows, grid: FloatVec, out: FloatVec) -> None:
    """ŵ = Σ_j b_j·w_j per row, summed in grid order (the same bits alone or in any batch)."""
    for r in range(len(post)):
        acc = 0.0
        b = post[r]
        for j in range(len(grid)):
            acc += b[j] * grid[j]
        out[r] = acc


# -- the simulated humans (MODEL.md §8): a counter-based random stream and the draws built on it ---------
#
# Every random number of a simulated participant is a pure function of its row's two 32-bit keys (from
# the seed, the participant and the mission position) and a counter (c1, c2): the site and a slot within
# it. Nothing is drawn in sequence, so a row gives the same numbers alone or in any batch, constructs no
# generator, and a rejection sampler that needs one more try at one site changes no other site's numbers.
# Integer arithmetic stays below 2⁶³ (numba's int64 must not overflow; Python's ints never do), so both
# ways compute the same integers; the floating-point steps are the IEEE operations and libm's log, exp,
# cos, the same in both.

_M32 = 0xFFFFFFFF
_TWO_PI = 2.0 * math.pi
_GAMMA_TRIES = 32
"""Marsaglia–Tsang accepts a try with probability ≥ 0.95 for shape ≥ 1: 32 tries fail with probability
< 1e-40 (then the draw is the distribution's mode, so the function stays total and deterministic)."""
GAMMA_SLOTS = 1 + 3 * _GAMMA_TRIES
"""Slots one Gamma draw may use: a boost uniform, then a normal (two slots) and a uniform per try."""
SLOT_BETA_B = 100
SLOT_CHOICE = 2 * SLOT_BETA_B
SLOT_RATING_NOISE = SLOT_CHOICE + 1
"""A site's slots: the Beta draw's two Gammas (0.. and SLOT_BETA_B..), the choice, the rating noise (two)."""


def _mul32(x: int, m: int) -> int:
    """x·m mod 2³² for x, m < 2³² in two products below 2⁴⁹ (so int64 never overflows)."""
    return (x * (m & 0xFFFF) + (((x * (m >> 16)) & 0xFFFF) << 16)) & _M32


def _h32(x: int) -> int:
    """triple32, C. Wellons' 32-bit integer hash (a bijection with very low avalanche bias)."""
    x ^= x >> 17
    x = _mul32(x, 0xED5AD4BB)
    x ^= x >> 11
    x = _mul32(x, 0xAC4C1B51)
    x ^= x >> 15
    x = _mul32(x, 0x31848BAB)
    x ^= x >> 14
    return x


def _uniform(ka: int, kb: int, c1: int, c2: int) -> float:
    """The stream's uniform at counter (c1, c2), in (0, 1), with 52 random bits.

    Both halves of the result depend on both keys, so two rows whose keys agree in one 32-bit half still
    get unrelated numbers."""
    g = _h32(c1 ^ _h32(c2))
    x = _h32(ka ^ g)
    y = _h32(kb ^ _h32(g ^ 0x5BD1E995))
    hi = _h32(x ^ y)
    lo = _h32(hi ^ y ^ 0x68E31DA4)
    return ((hi >> 6) * 67108864.0 + (lo >> 6) + 0.5) * (1.0 / 4503599627370496.0)


def _normal(ka: int, kb: int, c1: int, c2: int) -> float:
    """A standard normal from the uniforms at slots c2 and c2 + 1 (Box–Muller)."""
    u1 = _uniform(ka, kb, c1, c2)
    u2 = _uniform(ka, kb, c1, c2 + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


def _gamma(shape: float, ka: int, kb: int, c1: int, c2: int) -> float:
    """Gamma(shape, 1) by Marsaglia & Tsang (2000), from slots c2 .. c2 + GAMMA_SLOTS − 1; a shape below 1
    is drawn as Gamma(shape + 1)·U^(1/shape)."""
    a = shape
    boost = 1.0
    if a < 1.0:
        boost = math.exp(math.log(_uniform(ka, kb, c1, c2)) / a)
        a += 1.0
    d = a - 1.0 / 3.0
    c = 1.0 / math.sqrt(9.0 * d)
    for k in range(_GAMMA_TRIES):
        s = c2 + 1 + 3 * k
        z = _normal(ka, kb, c1, s)
        v = 1.0 + c * z
        if v <= 0.0:
            continue
        v = v * v * v
        u = _uniform(ka, kb, c1, s + 2)
        zz = z * z
        if u < 1.0 - 0.0331 * zz * zz or math.log(u) < 0.5 * zz + d * (1.0 - v + math.log(v)):
            return d * v * boost
    return d * boost


def stream_keys_rows(seed: np.ndarray | list[int], participant: np.ndarray | list[int],
                     position: np.ndarray | list[int], ka: np.ndarray | list[int], kb: np.ndarray | list[int]) -> None:
    """Each row's two stream keys from (seed, participant, mission position); seeds are 64-bit integers,
    participant and position below 2³² (position 0 is the participant's own, mission-independent stream)."""
    for r in range(len(seed)):
        s = seed[r]
        s_lo = s & _M32
        s_hi = (s >> 32) & _M32
        p = participant[r] & _M32
        m = position[r] & _M32
        ka[r] = _h32(s_lo ^ _h32(s_hi ^ _h32(p ^ _h32(m ^ 0x2545F491))))
        kb[r] = _h32(s_hi ^ _h32(s_lo ^ _h32(m ^ _h32(p ^ 0x9E3779B9))))


def normal_rows(ka: np.ndarray | list[int], kb: np.ndarray | list[int], c1: int, c2: int, out: FloatRows) -> None:
    """Standard normals ``out[r][j]`` of each row's stream at (c1, c2 + 2j) (two slots each)."""
    for r in range(len(out)):
        row = out[r]
        for j in range(len(row)):
            row[j] = _normal(ka[r], kb[r], c1, c2 + 2 * j)


def human_rate_rows(ka: np.ndarray | list[int], kb: np.ndarray | list[int], site: int, alpha: FloatVec,
                    beta: FloatVec, noise: FloatVec, step: float, top: float, trust: FloatVec, trust_sum: FloatVec,
                    rating: FloatVec) -> None:
    """Each simulated human's trust after ``site`` sites (0: before the first), t ~ Beta(α, β) drawn as
    G_α / (G_α + G_β), and its rating on the slider: 100·t plus Gaussian slider noise of SD ``noise[r]``
    points, rounded to the step and kept within 0..``top``. ``trust_sum`` adds up t over sites 1..N."""
    for r in range(len(alpha)):
        g1 = _gamma(alpha[r], ka[r], kb[r], site, 0)
        g2 = _gamma(beta[r], ka[r], kb[r], site, SLOT_BETA_B)
        t = g1 / (g1 + g2)
        trust[r] = t
        if site > 0:
            trust_sum[r] += t
        x = t * top
        if noise[r] > 0.0:
            x += noise[r] * _normal(ka[r], kb[r], site, SLOT_RATING_NOISE)
        v = math.floor(x / step + 0.5) * step
        rating[r] = min(max(v, 0.0), top)


def human_choose_rows(ka: np.ndarray | list[int], kb: np.ndarray | list[int], site: int, trust: FloatVec,
                      wh: FloatVec, kappa: FloatVec, d: FloatVec, rec: np.ndarray | list[int], hl: float, tc: float,
                      action: np.ndarray | list[int]) -> None:
    """Each simulated human's action at ``site`` (MODEL.md §4): follow the recommendation with probability
    t + (1 − t)·q_{aʳ}, with q from its own weight and rationality; else the other action."""
    for r in range(len(trust)):
        x = kappa[r] * (wh[r] * hl * d[r] - (1.0 - wh[r]) * tc)
        q_rec = _q_no_robot(x) if rec[r] == 0 else _q_no_robot(-x)  # q₁(x) = q₀(−x)
        t = trust[r]
        follow = t + (1.0 - t) * q_rec
        action[r] = rec[r] if _uniform(ka[r], kb[r], site, SLOT_CHOICE) < follow else 1 - rec[r]
