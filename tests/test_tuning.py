"""Gain synthesis (tensdrake.control.tuning) on the real chapter-8 plants and on truth models.

The plants are linearised once per module at two operating points of Table 16: t = 0.5 s (the home
pose, 0 and T) and t = 1.0 s (T/2, the softest pose, where stability is decided); the full five-point
figures are the CLI's and the benchmark's.
"""

from dataclasses import replace

import control
import numpy as np
import pytest

from tensdrake import catalog
from tensdrake.cable_law import cable_parameters, series_stiffness
from tensdrake.control import iff, lti, tuning
from tensdrake.diagrams.equilibrium import solve_equilibrium
from tensdrake.diagrams.vibration_plants import operating_point, vibration_plant
from tensdrake.trajectory import ReferenceMotion

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

TIMES = [0.5, 1.0]


def _problem(variant, times=TIMES):
    m = catalog.load("manipulator")
    motion = ReferenceMotion(m)
    ops = [operating_point(m, t, motion, "dynamics") for t in times]
    plants = [vibration_plant(m, op, variant) for op in ops]
    ks, bs, la, ca = cable_parameters(m)
    axial = series_stiffness(ops[0].rest_lengths, ks, la, ca)[6:12]
    return m, plants, tuning.Problem.from_statespaces(plants, times, ks[6], axial, name=variant)


@pytest.fixture(scope="module")
def pa2():
    return _problem("pa2")


@pytest.fixture(scope="module")
def pa1():
    return _problem("pa1")


@pytest.fixture(scope="module")
def pa2_table16():
    """Table 16's operating points: 0 and T, T/4 and 3T/4 are the same poses (mirror images), so these
    three give the five-point assembly's norms."""
    return _problem("pa2", [0.5, 0.75, 1.0])


def _independent_poles(P, K):
    """Closed-loop poles by python-control's interconnect of the named plant and controller."""
    return np.linalg.eigvals(np.asarray(lti.close_loop(P, K).A))


def _independent_hinf_dB(plants, K):
    return max(20 * np.log10(control.linfnorm(lti.close_loop(P, K))[0]) for P in plants)


def test_pure_iff_is_unstable_for_every_gain_and_the_search_says_why(pa2):
    """The integrators' poles leave s = 0 into the right half-plane: G_yu(0) is positive definite at
    home and the stroke-to-tension plant has real zeros +-sigma (the structure without the active
    cables' stiffness is a mechanism that gravity destabilises)."""
    _, plants, pr = pa2
    diag = tuning.dc_diagnosis(pr)
    assert diag[0]["dc_gain_positive"] == 6 and len(diag[0]["rhp_zeros_rad_s"]) == 6
    assert max(diag[1]["rhp_zeros_rad_s"]) > 50.0          # T/2: up to ~101 rad/s
    law = tuning.SingleIFF(pr)
    for g in (1.0, 70.0, 4e3):
        assert np.max(_independent_poles(plants[0], law.controller([g])).real) > 0
    r = tuning.tune(pr, law)
    assert not r.feasible and r.params is None and "right half-plane" in r.message


def test_dc_gain_is_the_static_solve(pa2):
    """G_yu(0) at home (statics hold) equals the finite difference of the nonlinear static equilibrium
    with cable 7's stroke changed (rest length and transducer rest length both + h: exactly the stroke
    of the force law, the series stiffness unchanged): 1e-3 relative of the column, the central
    difference's truncation and the solves' tolerance at h = 1e-6 m."""
    m = pa2[0]
    op = operating_point(m, None)
    lp = lti.LoopPlant.from_ss(vibration_plant(m, op, "pa2"))
    G0 = lp.static_gain()
    h = 1e-6
    col = []
    for sgn in (1, -1):
        cables = list(m.cables)
        c7 = cables[6]
        cables[6] = replace(c7, piezo=replace(c7.piezo, rest_length=c7.piezo.rest_length + sgn * h))
        L0 = op.rest_lengths.copy()
        L0[6] += sgn * h
        eq = solve_equilibrium(replace(m, cables=tuple(cables)), L0, q_guess=op.q, bilateral=True)
        col.append(eq.tensions[6:12])
    fd = (col[0] - col[1]) / (2 * h)
    assert np.allclose(fd, G0[:, 0], rtol=0, atol=1e-3 * np.max(np.abs(G0[:, 0])))
    assert G0[0, 0] > 0           # lengthening cable 7 raises its own static tension: the wrong way for IFF


def test_returned_gains_are_stable_at_every_operating_point(pa2):
    """For every law the default search returns, the loop assembled independently (interconnect by
    names, the named controller) has all poles in the left half-plane at every operating point, and the
    reported H-infinity norm is python-control's linfnorm of those loops (1e-5 dB, 1.2e-6 relative: the
    zoom-and-parabola peak search against ab13dd's bisection, measured within 3e-7)."""
    _, plants, pr = pa2
    for name, hp, cap in (("single", True, None), ("multi", True, 60), ("dvf", False, None), ("ppf", False, None)):
        law = tuning.LAWS[name](pr, highpass=hp)
        r = tuning.tune(pr, law, max_evaluations=cap)
        assert r.feasible, name
        K = law.controller(r.params)
        for P in plants:
            assert np.max(_independent_poles(P, K).real) < 0, name
            assert np.max(_independent_poles(P, law.controller(r.params * tuning.GAIN_MARGIN * 0.999)).real) < 0
        assert r.hinf_closed_dB == pytest.approx(_independent_hinf_dB(plants, K), abs=1e-5), name
        assert r.hinf_closed_dB < r.hinf_open_dB


def test_single_gain_search_is_global_over_the_stable_interval(pa2):
    """The scan + Brent optimum is below every gain of a dense brute-force grid of the stable interval,
    and NLopt's COBYLA through MathematicalProgram (other starts) finds the same optimum (1e-3 dB)."""
    _, _, pr = pa2
    law = tuning.SingleIFF(pr, highpass=True)
    r = tuning.tune(pr, law)
    # the feasible gains: stable up to twice them, i.e. below the first instability / 2 (bisection 1e-4)
    top = np.log10(r.params[0] * r.upward_gain_margin / tuning.GAIN_MARGIN) - 1e-4
    grid = np.linspace(-1, top, 60)
    brute = [tuning.evaluate(pr, law.matrices([10 ** x])).peak_dB for x in grid]
    assert r.hinf_closed_dB <= min(brute) + 1e-6
    n = tuning.tune(pr, law, method="nlopt", starts=2, x0=[10.0])
    assert n.hinf_closed_dB == pytest.approx(r.hinf_closed_dB, abs=1e-3)


def test_as_thesis_search_reproduces_table_17_order_and_reports_instability(pa1):
    """fminsearch from g = 0 on the author's structure of P_a1 (two operating points here) lands within a
    factor 2 of Table 17's g = 25.58e3, with an unstable loop it reports (the thesis did not check)."""
    _, _, pr = pa1
    w, law = tuning.thesis_structure(pr, "single")
    r = tuning.tune(w, law, as_thesis=True)
    assert 12e3 < r.params[0] < 52e3
    assert not r.evaluation.stable_all and r.evaluation.max_real.max() > 1.0
    assert r.hinf_open_dB - r.hinf_closed_dB > 10.0            # the thesis: 14.15 dB
    with pytest.raises(tuning.TuningError, match="author's structure"):
        tuning.tune(pr, tuning.SingleIFF(pr), as_thesis=True)


def test_the_authors_structure_is_his_interconnection(pa2):
    """Independent truth: iff_multiop.m's loop built block by block with python-control's interconnect
    (plant P, F0 = s/(s+1) on every y, the integrator C0 = g/(k_s s), F1 = s/(s+1e-3) on every z, named
    signals) against the library's (the plant with F1 appended, the law behind F0 as one minimal state
    space, LoopPlant.close): the same frequency response w -> z from 1e-4 to 1e4 rad/s (1e-7 relative
    to the peak: round-off of two realisations), and the same poles but one at s = 0 per loop, the
    integrator F0's zero cancels (the author's unsimplified connect keeps it, reached by no signal)."""
    _, plants, pr = pa2
    P = plants[1]                       # T/2
    g = 4e3
    y = [n for n in P.output_labels if n.startswith("y_")]
    u = [n for n in P.input_labels if n.startswith("u_")]
    z = [n for n in P.output_labels if n.startswith("z")]
    wn = [n for n in P.input_labels if n.startswith("w")]
    n = len(y)
    F0 = control.ss(-np.eye(n), np.eye(n), -np.eye(n), np.eye(n), inputs=y, outputs=[f"v{i}" for i in range(n)])
    C0 = control.ss(np.zeros((n, n)), np.eye(n), g / pr.normaliser * np.eye(n), np.zeros((n, n)),
                    inputs=[f"v{i}" for i in range(n)], outputs=u)
    F1 = control.ss(-1e-3 * np.eye(len(z)), np.eye(len(z)), -1e-3 * np.eye(len(z)), np.eye(len(z)), inputs=z,
                    outputs=[f"zz{i}" for i in range(len(z))])
    T1 = control.interconnect([P, F0, C0, F1], inplist=wn, outlist=[f"zz{i}" for i in range(len(z))],
                              check_unused=False)
    weighted, law = tuning.thesis_structure(pr.subset([1]), "single")
    A, B, C, D = weighted.plants[0].close(*law.matrices([g]))
    omega = np.logspace(-4, 4, 41)
    ours = lti.FrequencyResponse(A, B, C, D).sigma_max(omega)
    theirs = lti.FrequencyResponse(np.asarray(T1.A), np.asarray(T1.B), np.asarray(T1.C), np.asarray(T1.D)).sigma_max(omega)
    assert np.abs(ours - theirs).max() < 1e-7 * theirs.max()
    p_ours = np.sort_complex(np.linalg.eigvals(A))
    p_theirs = np.linalg.eigvals(np.asarray(T1.A))
    assert np.sum(np.abs(p_theirs) < 1e-9) == n
    rest = np.sort_complex(p_theirs[np.abs(p_theirs) >= 1e-9])
    assert len(rest) == len(p_ours) and np.abs(rest - p_ours).max() < 1e-6 * np.abs(p_ours).max()


def test_the_thesis_search_lands_on_table_17_and_18_for_p_a2(pa2_table16):
    """The author's search (F0, F1, the peak over all frequencies, fminsearch from 0) on P_a2 at Table
    16's points: the gain within 10 % of Table 17's 4e3 m/s (measured 3.85e3; at 0 and T/2 alone it stops
    at a local minimum near 450 m/s), Table 18's three modes and H-infinity attenuation within 1 dB (the
    mode-2 band of peaks averaged), an unstable loop. Without F0 the same cost over all frequencies has
    a floor that no gain lowers (the slow unstable poles' DC gain), so the search needs it."""
    _, _, pr = pa2_table16
    w, law = tuning.thesis_structure(pr, "single")
    r = tuning.tune(w, law, as_thesis=True)
    assert r.params[0] == pytest.approx(4e3, rel=0.1) and not r.evaluation.stable_all
    a = tuning.attenuation(w, law.matrices(r.params), hinf_open=r.hinf_open_dB, hinf_closed=r.hinf_closed_dB)
    for k, v in tuning.THESIS_ATTENUATION_DB["pa2"]["single"].items():
        assert a[k] == pytest.approx(v, abs=1.0), k
    plain = tuning.SingleIFF(pr.with_output_weight())
    floor = [tuning.evaluate(pr, plain.matrices([x])).peak_dB for x in (1e2, 1e3, 4e3, 1e4)]
    assert min(floor) > r.hinf_closed_dB + 10.0


def test_near_optimal_range_against_a_dense_brute_force(pa2):
    """The band of gains whose cost is within 0.5 dB of the minimum: its edges are where a dense grid's
    cost (2000 points over the grid's decades) crosses min + 0.5 dB, to the bisection's 1e-3 in log10
    plus the dense grid's spacing."""
    _, _, pr = pa2
    w, law = tuning.thesis_structure(pr, "single")
    r = tuning.near_optimal_range(w, law, gains=np.logspace(2.5, 4.5, 41), reference_gain=4e3)
    dense = np.logspace(2.5, 4.5, 2000)
    cost = np.array([tuning.evaluate(w, law.matrices([g])).peak_dB for g in dense])
    assert r["minimum_dB"] >= cost.min() - 1e-9
    inside = dense[cost <= r["minimum_dB"] + 0.5]
    lo, hi = r["range"]
    tol = 1e-3 + 2.0 / 1000
    assert abs(np.log10(lo) - np.log10(inside.min())) < tol and abs(np.log10(hi) - np.log10(inside.max())) < tol
    assert r["reference_inside"] == (lo <= 4e3 <= hi)


def test_preumont_maximum_damping_on_the_single_mode_plant():
    """damping_vs_gain on Preumont's truth model: the largest damping over gains is (Omega - omega) /
    (2 omega), at g = Omega sqrt(Omega/omega) x k_s / k_a (1e-3: a 2001-point grid in g)."""
    Om, om, k_a, k_s = 2 * np.pi * 15, 2 * np.pi * 15 / 1.1, 1.2e5, 1.79e5
    P0 = iff.single_mode_force_plant(Om, om, k_a)
    P = control.ss(P0.A, np.hstack([[[0.0], [1.0]], np.asarray(P0.B)]), np.vstack([[[0.0, 1.0]], np.asarray(P0.C)]),
                   [[0.0, 0.0], [0.0, float(np.asarray(P0.D)[0, 0])]], inputs=["w_1", "u_1"], outputs=["z_1", "y_1"])
    pr = tuning.Problem.from_statespaces([P], [0.0], k_s, k_a)
    g_opt = iff.preumont_optimal_gain(Om, om) * k_s / k_a
    gains = g_opt * np.logspace(-0.5, 0.5, 2001)
    loc = tuning.damping_vs_gain(pr, tuning.SingleIFF, gains)
    (branch,) = loc["operating_points"][0]["branches"]
    assert branch["start_Hz"] == pytest.approx(15.0) and branch["end_Hz"] == pytest.approx(15.0 / 1.1, rel=1e-6)
    k = int(np.nanargmax(branch["damping"]))
    assert branch["max_damping"] == pytest.approx(iff.preumont_max_damping(Om, om), rel=1e-6)
    assert branch["preumont_max_damping"] == pytest.approx(iff.preumont_max_damping(Om, om), rel=1e-9)
    assert gains[k] == pytest.approx(g_opt, rel=1e-3)


def test_central_lq_gradient_and_result(pa2):
    """Eq. 3.6's gradient equals central finite differences of eq. 3.5's cost (1e-4 relative), and the
    LQ's gain matrix lowers the quadratic cost from the decentralised start and stays stable."""
    _, plants, pr = pa2
    law = tuning.CentralIFF(pr, highpass=True)
    g = tuning.tune(pr, tuning.SingleIFF(pr, highpass=True)).params[0]
    rng = np.random.default_rng(0)
    G = g * (np.eye(6) + 0.05 * rng.normal(size=(6, 6)))
    J, grad = tuning.lq_cost(pr, law, G)
    E = rng.normal(size=(6, 6))
    h = 1e-4 * g
    fd = (tuning.lq_cost(pr, law, G + h * E)[0] - tuning.lq_cost(pr, law, G - h * E)[0]) / (2 * h)
    assert np.sum(grad * E) == pytest.approx(fd, rel=1e-4)
    r = tuning.central_lq(pr, law, max_iter=15)
    assert r.starts[0]["lq_cost"] < r.starts[0]["lq_cost_start"]
    for P in plants:
        assert np.max(_independent_poles(P, law.controller(r.params)).real) < 0


def test_energy_is_dissipated_by_iff(pa2):
    """Under white noise the collocated IFF loops take energy out of the structure (mean F d(delta)/dt
    > 0 in this package's sign), and the stroke is the integral of g/k_s times the tension: its RMS
    follows from the same covariance."""
    _, _, pr = pa2
    law = tuning.SingleIFF(pr, highpass=False)
    e = tuning.energy(pr, law.matrices([50.0]))
    assert all(x is None for x in e)      # pure IFF: unstable, no stationary response
    law = tuning.SingleIFF(pr, highpass=True)
    r = tuning.tune(pr, law)
    e = tuning.energy(pr, law.matrices(r.params))
    assert all(x is not None and x["total_power_W"] > 0 for x in e)
    assert all(min(x["rms_stroke_m"]) > 0 for x in e)


def test_law_matrices_are_the_named_controllers(pa2):
    """The fast matrices a search uses (series formula, precomputed unit laws) have the frequency response
    of the named state space the station realises (laws.with_highpass etc.): 1e-9 relative."""
    _, _, pr = pa2
    w = np.logspace(0, 4, 9)
    for name, p in (("single", [70.0]), ("multi", [10.0, 20, 30, 40, 50, 60]), ("dvf", [100.0]), ("ppf", [0.3]),
                    ("central", (np.eye(6) + 0.1).ravel() * 50)):
        for hp in (False, True):
            law = tuning.LAWS[name](pr, highpass=hp)
            fast = lti.FrequencyResponse(*law.matrices(p))(w)
            ref = lti.FrequencyResponse(*lti.controller_matrices(law.controller(p), law.cables))(w)
            # (the reference passes through minreal: round-off ~1e-11 of the peak where the high-pass makes it tiny)
            assert np.allclose(fast, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max()), (name, hp)


def test_stroke_limit_bounds_the_rms_stroke(pa2):
    """With a stroke limit the search keeps the RMS stroke under the noise at or below it (the largest gain
    that does, when the norm falls with the gain), and the stroke is the covariance's, recomputed here
    by integrating the stroke's power spectrum (1e-3: a 20001-point trapezoid)."""
    _, _, pr = pa2
    law = tuning.SingleIFF(pr, highpass=True)
    free = tuning.tune(pr, law)
    limit = 0.3 * tuning.rms_stroke(pr, law.matrices(free.params))
    r = tuning.tune(pr, law, stroke_rms=limit)
    got = tuning.rms_stroke(pr, law.matrices(r.params))
    assert got <= limit * (1 + 1e-9) and got > 0.98 * limit and r.params[0] < free.params[0]
    # the variance as the integral of the two-sided PSD: (1/2pi) int |H_wu(jw)|^2 W dw over all w
    K = tuning.prune(law.matrices(r.params))
    W = tuning.noise_intensity(pr)
    worst = 0.0
    for j in pr.unique:
        lp = pr.plants[j]
        A, B, C, D = lp.close(*K)
        Cu = np.hstack([np.zeros((6, lp.A.shape[0])), K[2]])
        w = np.concatenate([[0.0], np.logspace(-2, 6, 20000)])
        H = lti.FrequencyResponse(A, B, Cu, np.zeros((6, B.shape[1])))(w)
        psd = np.einsum("kpm,m,kpm->kp", H, W, H.conj()).real
        var = 2 * np.trapezoid(psd, w, axis=0) / (2 * np.pi)
        worst = max(worst, float(np.sqrt(var.max())))
    assert worst == pytest.approx(got, rel=1e-3)
