"""Design response spectra, the spectrum-compatible PSD, ``seismic.pga_g`` and their input
checks (docs/earthquake.md, decisions.md D-120 … D-127).

The proofs are two independent routes to one answer: the PSD is found from an analytical
peak model (vbipem.excitation.compatible), the check computes the response spectra of
ground-motion samples drawn by the MCM engine's own synthesis
(:func:`vbipem.solvers.drivers.mcm.seismic_histories`) with an exact piecewise-linear oscillator
(:func:`vbipem.excitation.response_spectrum`) and compares their mean with the target.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from vbipem.cli import main
from vbipem.errors import CaseError
from vbipem.excitation import (
    CloughPenzien,
    EC8Spectrum,
    GB50011Spectrum,
    TableSpectrum,
    compatible_psd,
    design_spectrum,
    expected_peak_acceleration,
    fit_clough_penzien,
    ground_psd,
    mean_peak_spectrum,
    response_spectrum,
)
from vbipem.excitation.compatible import Envelope
from vbipem.excitation.design_spectra import GB50011_TG_S
from vbipem.excitation.seismic import STANDARD_GRAVITY
from vbipem.solvers.blocks.source_blocks import seismic_block_at, vertical_spectrum
from vbipem.solvers.drivers.mcm import sample_rngs, seismic_histories

G = STANDARD_GRAVITY
BAND = (0.2 * math.pi, 100.0 * math.pi)
#: the periods of the check: EN 1998-1 §3.2.3.1.2 asks the mean of artificial records to stay
#: within the target in the structure's range; the issue's range is 0.1 s to 4 s
PERIODS = np.geomspace(0.1, 4.0, 16)
DT = 0.005
N_SAMPLES = 200

EC8 = {"seismic.spectrum": "ec8", "seismic.ec8.ground_type": "B", "seismic.ec8.ag_g": 0.25}
EC8_T2 = {
    "seismic.spectrum": "ec8",
    "seismic.ec8.type": 2,
    "seismic.ec8.ground_type": "D",
    "seismic.ec8.ag_g": 0.1,
    "seismic.ec8.importance": 1.2,
}
GB = {
    "seismic.spectrum": "gb50011",
    "seismic.gb50011.design_acceleration_g": 0.2,
    "seismic.gb50011.site_class": "II",
    "seismic.gb50011.group": 2,
}
TABLE = {
    "seismic.spectrum": "table",
    "seismic.table.period_s": [0.1, 0.5, 1.0, 4.0],
    "seismic.table.sa_g": [0.5, 0.8, 0.4, 0.05],
}


# ---- the code spectra: the standards' formulas at hand-computed points ---------------------
def test_ec8_spectrum_closed_form():
    """EN 1998-1 Eqs. 3.2–3.5, Table 3.2 type 1 ground B (S 1.2, T_B 0.15, T_C 0.5, T_D 2),
    a_g = γ_I a_gR = 1.2 × 0.25 = 0.3 g: S_e(0) = a_g S = 0.36 g, plateau 2.5 a_g S = 0.9 g,
    S_e(1 s) = 0.9 × 0.5/1, S_e(3 s) = 0.9 × 0.5 × 2/9."""
    sp = EC8Spectrum(1, "B", 0.25, 1.2)
    got = sp.sa_g([0.0, 0.075, 0.15, 0.3, 0.5, 1.0, 2.0, 3.0])
    want = [0.36, 0.36 * (1 + 0.5 * 1.5), 0.9, 0.9, 0.9, 0.45, 0.225, 0.1]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    # Table 3.3, type 2 ground C: S 1.5, T_B 0.10, T_C 0.25, T_D 1.2
    assert EC8Spectrum(2, "C", 0.1).corner_periods == (1.5, 0.1, 0.25, 1.2)
    np.testing.assert_allclose(EC8Spectrum(2, "C", 0.1).sa_g([0.2, 2.0]), [0.375, 0.375 * 0.3 / 4])


def test_gb50011_spectrum_closed_form():
    """GB 50011-2010 §5.1.5 at 5 %: γ 0.9, η₁ 0.02, η₂ 1; site II, group 2: T_g = 0.40 s
    (Table 5.1.4-2); α(0) = 0.45 α_max, α(1 s) = (0.4/1)^0.9 α_max, α(3 s) = (0.2^0.9 −
    0.02 (3 − 2)) α_max."""
    sp = GB50011Spectrum(0.16, "II", 2)
    assert sp.tg_s == 0.40
    got = sp.sa_g([0.0, 0.05, 0.1, 0.4, 1.0, 3.0, 6.0])
    a = 0.16
    want = [0.45 * a, 0.725 * a, a, a, 0.4**0.9 * a, (0.2**0.9 - 0.02) * a, (0.2**0.9 - 0.08) * a]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert GB50011_TG_S[3][4] == 0.90 and GB50011_TG_S[1][0] == 0.20


def test_table_spectrum_interpolates_log_log():
    sp = TableSpectrum([0.1, 1.0], [1.0, 0.1])
    np.testing.assert_allclose(
        sp.sa_g([0.05, 0.1, math.sqrt(0.1), 1.0, 2.0]),
        [1.0, 1.0, math.sqrt(0.1), 0.1, 0.1],
        rtol=1e-12,
    )


# ---- the proof: MCM samples of the engine's synthesis against the target -------------------
def _sample_spectra(case, n=N_SAMPLES, seed=11):
    """5 %-damped S_a (g) of n ground-acceleration samples at one support, (n_T, n)."""
    times = np.arange(0.0, 30.0, DT)
    acc = seismic_histories(case, np.array([0.0]), times, sample_rngs(seed, n))[2][0]
    return response_spectrum(acc, DT, PERIODS) / G, acc


@pytest.mark.parametrize("over", [EC8, EC8_T2, GB, TABLE], ids=["ec8-1B", "ec8-2D", "gb", "table"])
def test_samples_match_the_target_spectrum(paper_case, over):
    """Mean S_a of 200 samples within ±10 % of the target at every period in [0.1, 4] s.

    The samples (seed 11) are independent of the 100 the corrective pass drew. Sampling
    error: the coefficient of variation of one sample's S_a is 0.15–0.45 (largest at 4 s,
    where the strong phase holds one or two cycles), so the standard error of the mean of 200
    is at most 3.2 % (asserted below); measured, the mean stays within 0.92–1.05 of the
    target for two seeds. Without the corrective pass, the analytical PSD alone misses the
    table's 4 s point by 9–13 %; a peak model with the stationary variance (no energy
    envelope) overestimates the samples' long-period S_a by 12–20 %, so a PSD fitted with it
    fails here."""
    case = paper_case.with_overrides({**over, "analysis.sources": ["seismic"]})
    target = ground_psd(case)
    sa, _ = _sample_spectra(case)
    mean = sa.mean(axis=1)
    se = sa.std(axis=1, ddof=1) / math.sqrt(sa.shape[1]) / mean
    ratio = mean / design_spectrum(case.seismic).sa_g(PERIODS)
    assert np.max(se) < 0.032, se
    assert np.all(np.abs(ratio - 1.0) <= 0.10), dict(
        zip(PERIODS.round(3), ratio.round(3), strict=True)
    )
    assert target.mismatch < 2e-3 and not target.warnings


def test_paper_spectrum_peak_model_against_samples(paper_case):
    """The peak model on the paper's Clough–Penzien spectrum (no fitting involved): the mean
    S_a of 200 samples within ±8 % of mean_peak_spectrum at every period in [0.1, 4] s."""
    case = paper_case.with_overrides({"analysis.sources": ["seismic"]})
    sa, _ = _sample_spectra(case)
    model = mean_peak_spectrum(ground_psd(case), PERIODS, BAND)
    ratio = sa.mean(axis=1) / model
    assert np.all(np.abs(ratio - 1.0) <= 0.08), ratio.round(3)


@pytest.mark.parametrize("pga", [0.1, 0.4])
def test_pga_mapping_against_samples(paper_case, pga):
    """seismic.pga_g: the mean peak |a| of 200 samples within ±4 % of pga_g (the PGA's
    coefficient of variation ≈ 0.12: standard error 0.9 %; sampling at 5 ms lowers a peak by
    < 1 %)."""
    case = paper_case.with_overrides({"seismic.pga_g": pga, "analysis.sources": ["seismic"]})
    times = np.arange(0.0, 30.0, DT)
    acc = seismic_histories(case, np.array([0.0]), times, sample_rngs(5, N_SAMPLES))[2][0]
    mean_peak = np.abs(acc).max(axis=0).mean() / G
    assert abs(mean_peak / pga - 1.0) < 0.04, mean_peak
    # the spectrum is the paper's shape, S0 scaled: E[PGA] ∝ √S0
    cp = ground_psd(case)
    assert isinstance(cp, CloughPenzien) and cp.omega_g == 25.13
    assert expected_peak_acceleration(cp, BAND) / G == pytest.approx(pga, rel=1e-9)


# ---- the default unchanged ------------------------------------------------------------------
def test_default_spectrum_is_the_papers(paper_case):
    """ground_psd of the paper case is Table 1's Clough–Penzien object, to 1e-12, and the
    vertical one Eq. 2's with PGA_v = r PGA_h."""
    omega = np.geomspace(0.1, 400.0, 500)
    cp = CloughPenzien.from_intensity("VI")
    for case in (paper_case, paper_case.with_overrides({"seismic.spectrum": "clough_penzien"})):
        got = ground_psd(case)
        assert got == cp
        np.testing.assert_allclose(got.psd(omega), cp.psd(omega), rtol=1e-12, atol=0)
    r = paper_case.seismic.vertical_ratio
    v = CloughPenzien.from_pga(r * 0.05 * G)
    np.testing.assert_allclose(vertical_spectrum(paper_case).psd(omega), v.psd(omega), rtol=1e-12)


def test_pem_explicit_spectrum_equals_default(small_case):
    """A reduced PEM run with seismic.spectrum = "clough_penzien" given equals the default."""
    from vbipem.solvers.drivers.pem import pem_driver

    base = small_case.with_overrides(
        {
            "analysis.rail_model": "modal",
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 12,
            "analysis.dt_s": 0.01,
            "analysis.t_end_s": 1.0,
            "analysis.sources": ["seismic"],
        }
    )
    a = pem_driver(base)
    b = pem_driver(base.with_overrides({"seismic.spectrum": "clough_penzien"}))
    for k in a.data_vars:
        np.testing.assert_allclose(b[k].values, a[k].values, rtol=1e-12, atol=0, err_msg=k)


def test_pem_block_uses_ground_psd(paper_case):
    """The PEM seismic block's pseudo-excitation carries 2 S(ω) Δω of ground_psd, for a code
    spectrum and its vertical component (S_v = r² S_h)."""
    case = paper_case.with_overrides({**EC8, "seismic.direction": "lateral+vertical"})
    omega = np.geomspace(1.0, 200.0, 9)
    w = np.full(9, 0.5)
    block = seismic_block_at(case, np.array([0.0, 32.0]), omega, w)
    s = ground_psd(case).psd(omega)
    n_b = 2
    # one coherent pseudo vector, two uncorrelated component sets: lateral row 0, vertical n_b
    p = block.p.reshape(2 * n_b, 9, -1)
    np.testing.assert_allclose(np.sum(np.abs(p[0]) ** 2, axis=-1), 2 * s * w, rtol=1e-12)
    r = case.seismic.vertical_ratio
    np.testing.assert_allclose(np.sum(np.abs(p[n_b]) ** 2, axis=-1), r**2 * 2 * s * w, rtol=1e-12)


def test_level_scales_the_compatible_psd_exactly(paper_case):
    """The peak model is homogeneous (S_a ∝ √S): doubling a_g quadruples the PSD."""
    a = ground_psd(paper_case.with_overrides(EC8))
    b = ground_psd(paper_case.with_overrides({**EC8, "seismic.ec8.ag_g": 0.5}))
    np.testing.assert_allclose(b.values, 4.0 * a.values, rtol=1e-6)


# ---- fitted Clough–Penzien parameters -------------------------------------------------------
def test_fit_clough_penzien_recovers_a_known_spectrum():
    """The target is the mean peak spectrum of a known Clough–Penzien PSD (as a table): the
    fit returns its filter within 10 % and S0 within 15 %."""
    true = CloughPenzien(2e-3, omega_g=15.0, zeta_g=0.6, omega_f=1.5, zeta_f=0.6)
    t = np.geomspace(0.03, 6.0, 60)
    target = TableSpectrum(t, mean_peak_spectrum(true, t, BAND))
    fit = fit_clough_penzien(target, BAND)
    assert fit.omega_g == pytest.approx(15.0, rel=0.1)
    assert fit.zeta_g == pytest.approx(0.6, rel=0.1)
    assert fit.omega_f == pytest.approx(1.5, rel=0.1)
    assert fit.s0 == pytest.approx(2e-3, rel=0.15)


# ---- a target no PSD matches ----------------------------------------------------------------
def test_spike_warns_with_the_mismatch(paper_case, caplog):
    """A sharp spike (S_a × 8 over ±2 % of one period) cannot be a mean peak spectrum: the
    oscillators around it see the same PSD. Logged, carried on the PSD and in the case's
    plausibility warnings, with the achieved mismatch."""
    over = {
        "seismic.spectrum": "table",
        "seismic.table.period_s": [0.1, 0.49, 0.5, 0.51, 4.0],
        "seismic.table.sa_g": [0.3, 0.3, 2.4, 0.3, 0.05],
    }
    case = paper_case.with_overrides(over)
    with caplog.at_level(logging.WARNING, logger="vbipem.excitation.compatible"):
        psd = compatible_psd(TableSpectrum(*(over[k] for k in list(over)[1:])), BAND, Envelope())
    assert psd.mismatch > 0.05 and psd.warnings
    assert any("off by" in r.message for r in caplog.records)
    assert any("no stationary PSD matches" in w for w in case.plausibility_warnings())


# ---- bad input: one line naming the key, exit 2 ---------------------------------------------
BAD = [
    ({**EC8, "seismic.ec8.ground_type": '"F"'}, "seismic.ec8.ground_type"),
    ({**EC8, "seismic.ec8.ag_g": "-0.2"}, "seismic.ec8.ag_g"),
    ({**GB, "seismic.gb50011.site_class": '"V"'}, "seismic.gb50011.site_class"),
    ({**GB, "seismic.gb50011.group": "4"}, "seismic.gb50011.group"),
    ({**GB, "seismic.gb50011.alpha_max": "0.16"}, "seismic.gb50011"),
    ({**TABLE, "seismic.table.period_s": "[0.1, 0.5, 0.4, 4.0]"}, "seismic.table.period_s"),
    ({**TABLE, "seismic.table.period_s": "[0.0, 0.5, 1.0, 4.0]"}, "seismic.table.period_s"),
    ({**TABLE, "seismic.table.sa_g": "[0.5, -0.8, 0.4, 0.05]"}, "seismic.table.sa_g"),
    ({**TABLE, "seismic.table.sa_g": "[0.3, 0.5]"}, "seismic.table.sa_g"),
    ({"seismic.spectrum": '"gb50011"', "seismic.ec8.ag_g": "0.2"}, "seismic.ec8.ag_g"),
    ({"seismic.spectrum": '"ec8"', "seismic.ec8.ground_type": '"B"'}, "seismic.ec8.ag_g"),
    ({"seismic.pga_g": "0.2", "seismic.intensity": '"0"'}, "seismic.pga_g"),
    ({**EC8, "seismic.pga_g": "0.2"}, "seismic.pga_g"),
    ({**EC8, "seismic.intensity": '"0"'}, "seismic.intensity"),
    ({**EC8, "seismic.vertical_zeta_g": "0.5"}, "seismic.vertical_zeta_g"),
]


def _toml(v):
    if isinstance(v, str):
        return v if v[:1] in '"[-0123456789' else f'"{v}"'
    return str(v)


@pytest.mark.parametrize(("over", "key"), BAD)
def test_bad_spectrum_input_exit_2(over, key, capsys):
    """The command line in-process (vbipem.cli.main, the entry point's error mapping)."""
    args = ["case", "show"]
    for k, v in over.items():
        args += ["--set", f"{k}={_toml(v)}"]
    code = main(args)
    out = capsys.readouterr()
    assert code == 2, out
    lines = [ln for ln in out.err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and key in lines[0], out.err
    assert "Traceback" not in out.err and not out.out.strip()


def test_bad_input_in_python_names_the_key(paper_case):
    with pytest.raises(CaseError) as exc:
        paper_case.with_overrides({**EC8, "seismic.ec8.ground_type": "F"})
    assert exc.value.key == "seismic.ec8.ground_type"


def test_duration_sets_the_strong_phase(paper_case):
    case = paper_case.with_overrides({"seismic.duration_s": 8.0})
    assert case.seismic.tc_s == pytest.approx(case.seismic.tb_s + 8.0)
    # the longer strong phase raises the expected peak of the same spectrum
    cp = CloughPenzien.from_intensity("VI")
    long = expected_peak_acceleration(cp, BAND, Envelope(0.5, 8.5, 0.45))
    assert long > expected_peak_acceleration(cp, BAND, Envelope())


def test_gb50011_alpha_max_from_the_design_acceleration(paper_case):
    """GB 50011 Table 5.1.4-1: 0.20 g is α_max 0.16 (frequent) and 0.90 (rare); 0.15 g 0.12
    and 0.72."""
    for acc, level, alpha in ((0.2, None, 0.16), (0.2, "rare", 0.90), (0.15, "rare", 0.72)):
        over = {
            "seismic.spectrum": "gb50011",
            "seismic.gb50011.design_acceleration_g": acc,
            "seismic.gb50011.site_class": "III",
        }
        if level:
            over["seismic.gb50011.earthquake"] = level
        sp = design_spectrum(paper_case.with_overrides(over).seismic)
        assert isinstance(sp, GB50011Spectrum)
        assert sp.alpha_max == alpha and sp.tg_s == 0.45


@pytest.mark.slow
def test_pem_against_mcm_under_a_code_spectrum(small_case):
    """The two-span bridge without a train under EC8 type 1 B: PEM and MCM (300 samples)
    give the span-1 lateral acceleration and displacement SDs within the sampling band
    3/√(2N) = 12 % at the time of PEM's largest SD (measured: within 1 %)."""
    import vbipem

    case = small_case.with_overrides(
        {
            **EC8,
            "train.cars": [],
            "analysis.rail_model": "modal",
            "analysis.n_modes": 30,
            "analysis.t_end_s": 8.0,
            "analysis.sources": ["seismic"],
            "analysis.n_frequencies": "auto",
        }
    )
    pem = vbipem.run_pem(case)
    n = 300
    mcm = vbipem.run_mcm(case, samples=n, seed=4)
    for name in ("bridge_lateral_acceleration", "bridge_lateral_displacement"):
        p = pem[name].sel(span=1).values
        m = mcm[name].sel(span=1).values
        i = int(np.argmax(p))
        assert abs(m[i] / p[i] - 1.0) < 3.0 / math.sqrt(2 * n), (name, p[i], m[i])
