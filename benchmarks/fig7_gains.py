"""The paper's Fig. 7 gain study (section V-A) by simulation, next to the static gain conditions.

Run: ``python benchmarks/fig7_gains.py [--duration S] [--seeds N] [--shipped-noise] [--workers W]``.

For each of the four settings of ``sea_hri.control.gains.FIG7_SETTINGS`` ("very small", "small",
"well tuned", "too large"), this script

1. prints the gain conditions ``check_gains(gains, K, D_q)`` for the shipped two-link arm (``K``
   and ``D_q`` read from the robot, 50 N·m/rad and 2.5 N·m·s/rad): both sides of (34), (39), (62)
   and whether each holds;
2. runs the setting's shipped scenario ``scenarios/paper_fig7_<setting>.toml`` (circle (63),
   push (64) from 8.5 s to 11.6 s) for ``--duration`` s (default 40 s, about 3 circle periods
   of 4π s), once without measurement noise and once per seed (``--seeds``, default 1) with the
   "realistic" Gaussian noise of :data:`REALISTIC_NOISE` (q 1e-4 rad, dq 1e-3 rad/s, θ 1e-5 rad,
   dθ 1e-3 rad/s, force 0.05 N; seeds 7, 8, ...); ``--shipped-noise`` adds one run with the
   scenario file's own, larger, ``[noise]`` section (q, θ 5e-4 rad; dq, dθ 5e-3 rad/s);
3. prints per run: divergence time, rms / max tracking error ``|x − x_d(t)|`` (``x_d`` of the
   path (63), not the controller's re-planned reference) over the last full circle period, over
   [2 s, end] and over [2 s, t1 = 8.5 s) (before the push), the time from which the error stays
   below 1 cm and 1 mm (after the push, by construction, if the push moves the arm off the path),
   peak ``|τ|``, max and rms per-step ``|Δτ|`` (noise amplification), max observer error
   ``|e_o|``, and an oscillation indicator over the last period: the dominant frequency and
   amplitude of the error (FFT of each task coordinate after removing its mean; amplitude
   ``2|X_k|/N`` combined over coordinates) and the rms of the error content above 1 Hz;
4. prints a table (one row per run, with the conditions) and a verdict per setting against the
   paper's classification, with the thresholds stated in :func:`verdicts`.

The runs are spread over a ``ProcessPoolExecutor`` (``--workers``, default 2). On a 2-core
machine the defaults (8 runs of 40 s) take about 3 minutes.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import subprocess
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sea_hri.control.gains import FIG7_SETTINGS, GainReport, check_gains
from sea_hri.scenario import build, load_scenario, resolve_scenario_path
from sea_hri.sim.noise import NoiseConfig
from sea_hri.sim.simulation import simulate

SETTINGS = ("very_small", "small", "well_tuned", "too_large")

#: The paper's classification of Fig. 7 (section V-A), as the shipped scenarios describe it.
PAPER = {
    "very_small": "(62) fails; unstable / poor, slow tracking (Fig. 7(a))",
    "small": "(62) holds; stable but slow, large tracking error (Fig. 7(b))",
    "well_tuned": "(62) holds; small tracking error (Fig. 7(c))",
    "too_large": "amplified noise, oscillation, instability (Fig. 7(d))",
}

#: "Realistic" measurement noise (standard deviations, SI); the seed is set per run.
REALISTIC_NOISE = NoiseConfig(q_rad=1e-4, dq_rad_s=1e-3, theta_rad=1e-5, dtheta_rad_s=1e-3, force_N=0.05, seed=7)

HF_CUTOFF_HZ = 1.0  # error content above this counts as "oscillation / noise" in hf_rms


@dataclass(frozen=True)
class Job:
    """One simulation run."""

    setting: str
    label: str  # "none", "real s=7", "shipped"
    noise: NoiseConfig | None  # None: the scenario's own [noise]
    duration_s: float


@dataclass
class Result:
    """Figures of one run (SI unless the name says otherwise)."""

    setting: str
    label: str
    ok: bool = True
    error: str = ""
    wall_s: float = 0.0
    t_end: float = 0.0
    diverged_at_s: float | None = None
    rms_last: float = math.nan
    max_last: float = math.nan
    rms_2end: float = math.nan
    max_2end: float = math.nan
    rms_prepush: float = math.nan
    settle_1cm: float | None = None
    settle_1mm: float | None = None
    tau_max: float = math.nan
    dtau_max: float = math.nan
    dtau_rms: float = math.nan
    eo_max: float = math.nan
    eo_max_last: float = math.nan
    f_dom_hz: float = math.nan
    a_dom: float = math.nan
    hf_rms: float = math.nan
    notes: list[str] = field(default_factory=list)


def scenario_path(setting: str) -> Path:
    """The shipped scenario of a Fig. 7 setting."""
    return resolve_scenario_path(f"paper_fig7_{setting}")


def stays_below(t: np.ndarray, err: np.ndarray, threshold: float) -> float | None:
    """The time from which ``err`` stays below ``threshold`` to the end (``None``: never)."""
    above = np.nonzero(err >= threshold)[0]
    if above.size == 0:
        return float(t[0])
    k = int(above[-1]) + 1
    return float(t[k]) if k < t.size else None


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a**2))) if a.size else math.nan


def _max(a: np.ndarray) -> float:
    return float(np.max(a)) if a.size else math.nan


def run_job(job: Job) -> Result:
    """Build and simulate one run; return its figures (never raises: errors go to ``Result.error``)."""
    res = Result(job.setting, job.label)
    try:
        scenario = load_scenario(scenario_path(job.setting))
        scenario = dataclasses.replace(
            scenario, simulation=dataclasses.replace(scenario.simulation, duration_s=job.duration_s)
        )
        if job.noise is not None:
            scenario = dataclasses.replace(scenario, noise=job.noise)
        setup = build(scenario)
        measurement = setup.plant.reset(setup.q0)
        start = time.perf_counter()
        log = simulate(setup.plant, setup.controller, setup.human, job.duration_s, measurement=measurement)
        res.wall_s = time.perf_counter() - start
        t = np.asarray(log.t)
        res.t_end = float(t[-1]) if t.size else 0.0
        res.diverged_at_s = log.diverged_at_s
        x_d = np.array([np.array(setup.trajectory.evaluate(float(tk))[0]) for tk in t]).reshape(t.size, -1)
        e_vec = np.asarray(log.x) - x_d
        err = np.linalg.norm(e_vec, axis=1)
        period = 2.0 * math.pi / float(scenario.trajectory.omega_rad_s)
        t1 = float(scenario.human.pushes[0].t1_s) if scenario.human.pushes else math.inf
        last = t >= job.duration_s - period - 1e-9
        if res.diverged_at_s is not None:
            res.notes.append("diverged: windows truncated")
        w2 = t >= 2.0
        pre = w2 & (t < t1)
        res.rms_last, res.max_last = _rms(err[last]), _max(err[last])
        res.rms_2end, res.max_2end = _rms(err[w2]), _max(err[w2])
        res.rms_prepush = _rms(err[pre])
        res.settle_1cm = stays_below(t, err, 0.01)
        res.settle_1mm = stays_below(t, err, 0.001)
        tau = np.asarray(log.tau)
        res.tau_max = float(np.max(np.abs(tau))) if tau.size else math.nan
        if tau.shape[0] > 1:
            dtau = np.abs(np.diff(tau, axis=0))
            res.dtau_max = float(np.max(dtau))
            res.dtau_rms = float(np.sqrt(np.mean(dtau**2)))
        e_o = np.abs(np.asarray(log.e_o))
        res.eo_max = float(np.max(e_o)) if e_o.size else math.nan
        res.eo_max_last = float(np.max(e_o[last])) if np.any(last) else math.nan
        seg = e_vec[last]
        if seg.shape[0] >= 16:
            seg = seg - seg.mean(axis=0)
            dt = float(np.median(np.diff(t[last])))
            spec = np.fft.rfft(seg, axis=0)
            freqs = np.fft.rfftfreq(seg.shape[0], dt)
            amp = 2.0 * np.abs(spec) / seg.shape[0]
            comb = np.sqrt(np.sum(amp**2, axis=1))
            k = 1 + int(np.argmax(comb[1:]))
            res.f_dom_hz, res.a_dom = float(freqs[k]), float(comb[k])
            spec_hf = spec.copy()
            spec_hf[freqs < HF_CUTOFF_HZ] = 0.0
            hf = np.fft.irfft(spec_hf, n=seg.shape[0], axis=0)
            res.hf_rms = _rms(np.linalg.norm(hf, axis=1))
    except Exception as exc:
        res.ok = False
        res.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
    return res


def gain_reports() -> dict[str, tuple[GainReport, str]]:
    """``check_gains`` per setting with the shipped two-link ``K`` and ``D_q`` (and a note if the
    scenario's gains differ from ``FIG7_SETTINGS``)."""
    out: dict[str, tuple[GainReport, str]] = {}
    for setting in SETTINGS:
        setup = build(load_scenario(scenario_path(setting)).with_duration(0.01))
        K = np.asarray(setup.robot.sea.K, dtype=float)
        D_q = np.asarray(setup.robot.sea.D_q, dtype=float)
        note = f"K = {K.tolist()}, D_q = {D_q.tolist()}"
        if setup.gains != FIG7_SETTINGS[setting]:
            note += f"; NOTE: scenario gains {setup.gains} differ from FIG7_SETTINGS {FIG7_SETTINGS[setting]}"
        out[setting] = (check_gains(FIG7_SETTINGS[setting], K, D_q), note)
    return out


def cond_summary(report: GainReport) -> str:
    """Short form: ``34 ok 62b ok 62c FAIL ...`` of the required conditions."""
    parts = []
    for c in report.conditions:
        if c.required and c.name != "(62a)":  # (62a) is (34)
            parts.append(f"{c.name.strip('()')}:{'ok' if c.holds else 'FAIL'}")
    return " ".join(parts)


def _mm(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{1e3 * v:.3g}"


def _ts(v: float | None) -> str:
    return "never" if v is None else f"{v:.2f}"


def _g(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.3g}"


COLUMNS = (
    "setting",
    "noise",
    "conds",
    "div@s",
    "rms_last",
    "max_last",
    "rms_2-end",
    "max_2-end",
    "rms_2-t1",
    "t<1cm",
    "t<1mm",
    "|tau|max",
    "|dtau|max",
    "dtau_rms",
    "|e_o|max",
    "f_dom",
    "A_dom",
    "hf_rms",
)


def table(results: list[Result], reports: dict[str, tuple[GainReport, str]]) -> str:
    """The results as a Markdown table (errors in mm, times in s, torques in N·m, f in Hz)."""
    rows = [list(COLUMNS)]
    for r in results:
        if not r.ok:
            rows.append([r.setting, r.label, cond_summary(reports[r.setting][0]), "ERROR"] + [""] * (len(COLUMNS) - 4))
            continue
        rows.append(
            [
                r.setting,
                r.label,
                cond_summary(reports[r.setting][0]),
                "-" if r.diverged_at_s is None else f"{r.diverged_at_s:.2f}",
                _mm(r.rms_last),
                _mm(r.max_last),
                _mm(r.rms_2end),
                _mm(r.max_2end),
                _mm(r.rms_prepush),
                _ts(r.settle_1cm),
                _ts(r.settle_1mm),
                _g(r.tau_max),
                _g(r.dtau_max),
                _g(r.dtau_rms),
                _g(r.eo_max),
                _g(r.f_dom_hz),
                _mm(r.a_dom),
                _mm(r.hf_rms),
            ]
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(COLUMNS))]
    lines = ["| " + " | ".join(c.ljust(w) for c, w in zip(row, widths)) + " |" for row in rows]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def verdicts(results: list[Result], reports: dict[str, tuple[GainReport, str]]) -> dict[str, str]:
    """One line per setting against the paper's classification.

    Criteria (noisy runs: the worst over the seeds; ``wt`` = well tuned, same noise):

    * very small: reproduces "unstable" if a run diverges or the last-period rms error exceeds
      twice the pre-push one (growing); reproduces only "poor tracking" if bounded with a
      last-period rms error ≥ 1 cm; otherwise does not reproduce.
    * small: reproduces (slow / large error) if its last-period rms error is ≥ 2× well tuned's
      *and* ≥ 1 mm, or it reaches 1 cm ≥ 2 s later; otherwise does not reproduce (a ratio ≥ 2
      between two sub-millimetre errors is reported, but is not the paper's "large error").
    * well tuned: reproduces if no divergence and last-period max error < 1 cm.
    * too large: reproduces "unstable" if a run diverges; "noise amplification" if its rms
      ``|Δτ|`` or high-frequency error is ≥ 3× well tuned's with noise; otherwise does not reproduce.
    """
    by: dict[tuple[str, str], list[Result]] = {}
    for r in results:
        if r.ok:
            by.setdefault((r.setting, "none" if r.label == "none" else "noisy"), []).append(r)

    def worst(setting: str, kind: str, attr: str) -> float:
        vals = [getattr(r, attr) for r in by.get((setting, kind), [])]
        vals = [v for v in vals if v is not None and math.isfinite(v)]
        return max(vals) if vals else math.nan

    def settle(setting: str, kind: str) -> float:
        vals = [r.settle_1cm for r in by.get((setting, kind), [])]
        return max(math.inf if v is None else v for v in vals) if vals else math.nan

    def div(setting: str) -> list[str]:
        return [
            f"{r.label}@{r.diverged_at_s:.2f}s" for r in results if r.setting == setting and r.ok and r.diverged_at_s
        ]

    out: dict[str, str] = {}
    for s in SETTINGS:
        cond = "conditions hold" if reports[s][0].ok else f"conditions FAIL {[c.name for c in reports[s][0].failed]}"
        if not any(r.setting == s and r.ok for r in results):
            out[s] = f"no successful run ({cond})"
            continue
        d = div(s)
        rl_n, rl_z = worst(s, "noisy", "rms_last"), worst(s, "none", "rms_last")
        nums = f"rms_last {_mm(rl_z)} mm (no noise) / {_mm(rl_n)} mm (noise)"
        if s == "very_small":
            pre = worst(s, "noisy", "rms_prepush")
            if d or (math.isfinite(pre) and rl_n > 2 * pre):
                out[s] = f"reproduces 'unstable' ({cond}): diverged {d or '-'}, {nums}, pre-push rms {_mm(pre)} mm"
            elif max(rl_n, rl_z) >= 0.01:
                out[s] = (
                    f"reproduces 'poor tracking' only, does not reproduce 'unstable' ({cond}): bounded, {nums}, "
                    f"max_last {_mm(worst(s, 'noisy', 'max_last'))} mm, "
                    f"no divergence in {worst(s, 'noisy', 't_end'):.0f} s"
                )
            else:
                out[s] = f"does not reproduce ({cond}): tracks well, {nums}"
        elif s == "small":
            wt, wt_z = worst("well_tuned", "noisy", "rms_last"), worst("well_tuned", "none", "rms_last")
            st, st_wt = settle(s, "noisy"), settle("well_tuned", "noisy")
            ratio = rl_n / wt if wt > 0 else math.inf
            ratio_z = rl_z / wt_z if wt_z > 0 else math.inf
            extra = (
                f"{nums} vs well tuned {_mm(wt_z)} / {_mm(wt)} mm (x{ratio_z:.2g} / x{ratio:.2g}); "
                f"t<1cm {st:.2f} s vs {st_wt:.2f} s"
            )
            if d:
                out[s] = f"does not reproduce ({cond}): diverged {d}"
            elif ((ratio >= 2 or ratio_z >= 2) and max(rl_n, rl_z) >= 1e-3) or st - st_wt >= 2:
                out[s] = f"reproduces 'slow / larger error' ({cond}): {extra}"
            elif ratio >= 2 or ratio_z >= 2:
                out[s] = f"does not reproduce ({cond}): larger than well tuned but far below 1 mm, {extra}"
            else:
                out[s] = f"does not reproduce ({cond}): small ≈ well tuned, {extra}"
        elif s == "well_tuned":
            ml = max(worst(s, "noisy", "max_last"), worst(s, "none", "max_last"))
            if not d and ml < 0.01:
                out[s] = f"reproduces ({cond}): {nums}, max_last {_mm(ml)} mm"
            else:
                out[s] = f"does not reproduce ({cond}): diverged {d or '-'}, {nums}, max_last {_mm(ml)} mm"
        else:
            dt, dt_wt = worst(s, "noisy", "dtau_rms"), worst("well_tuned", "noisy", "dtau_rms")
            hf, hf_wt = worst(s, "noisy", "hf_rms"), worst("well_tuned", "noisy", "hf_rms")
            rdt = dt / dt_wt if dt_wt > 0 else math.inf
            rhf = hf / hf_wt if hf_wt > 0 else math.inf
            extra = (
                f"{nums}; rms|dtau| {_g(dt)} vs {_g(dt_wt)} N·m (x{rdt:.2g}), hf error {_mm(hf)} vs {_mm(hf_wt)} mm "
                f"(x{rhf:.2g}), |tau|max {_g(worst(s, 'noisy', 'tau_max'))} N·m"
            )
            if d:
                out[s] = f"reproduces 'unstable' ({cond}): diverged {d}; {extra}"
            elif rdt >= 3 or rhf >= 3:
                out[s] = f"reproduces 'noise amplification' only, not 'unstable' ({cond}): {extra}"
            else:
                out[s] = f"does not reproduce ({cond}): stable, no marked noise amplification; {extra}"
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0, help="simulated time per run [s] (default 40)")
    parser.add_argument("--seeds", type=int, default=1, help="noisy runs per setting (seeds 7, 8, ...; default 1)")
    parser.add_argument("--shipped-noise", action="store_true", help="add a run with the scenario file's [noise]")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args(argv)
    if not args.duration > 2.0:
        parser.error("--duration must be > 2 s")

    repo = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        head, dirty = "unknown", ""
    print(
        f"# Fig. 7 gain study  ({time.strftime('%Y-%m-%d %H:%M:%S %Z')}, git HEAD {head}"
        f"{', working tree modified' if dirty else ''})"
    )
    print(f"command: python {' '.join([Path(sys.argv[0]).name, *sys.argv[1:]])}")
    n = REALISTIC_NOISE
    print(
        f"realistic noise (std): q {n.q_rad:g} rad, dq {n.dq_rad_s:g} rad/s, theta {n.theta_rad:g} rad, "
        f"dtheta {n.dtheta_rad_s:g} rad/s, force {n.force_N:g} N; seeds {list(range(7, 7 + args.seeds))}"
    )
    shipped = load_scenario(scenario_path("well_tuned")).noise
    if args.shipped_noise:
        print(
            f"shipped noise (scenario files): q {shipped.q_rad:g}, dq {shipped.dq_rad_s:g}, "
            f"theta {shipped.theta_rad:g}, "
            f"dtheta {shipped.dtheta_rad_s:g}, force {shipped.force_N:g}, seed {shipped.seed}"
        )

    print("\n## Gain conditions (w = 0), check_gains(gains, K, D_q) for the shipped two_link")
    reports = gain_reports()
    for s in SETTINGS:
        rep, note = reports[s]
        print(f"\n{s}: {FIG7_SETTINGS[s]}\n  {note}; ok = {rep.ok}; paper: {PAPER[s]}")
        for c in rep.conditions:
            tag = "" if c.required else " (advisory)"
            print(f"  {c.name:<11}{tag:<11} lhs {c.lhs:>12.6g}  rhs {c.rhs:>12.6g}  {'holds' if c.holds else 'FAILS'}")
        print(f"  lambda_min P(33) = {rep.lambda_min_P33:.4g}, P(61) = {rep.lambda_min_P61:.4g}")

    jobs: list[Job] = []
    for s in SETTINGS:
        jobs.append(Job(s, "none", NoiseConfig(), args.duration))
        for i in range(args.seeds):
            jobs.append(Job(s, f"real s={7 + i}", dataclasses.replace(REALISTIC_NOISE, seed=7 + i), args.duration))
        if args.shipped_noise:
            jobs.append(Job(s, "shipped", None, args.duration))
    print(f"\n## Simulation: {len(jobs)} runs of {args.duration:g} s, {args.workers} workers", flush=True)
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, min(args.workers, os.cpu_count() or 1, len(jobs)))) as pool:
        results = list(pool.map(run_job, jobs))
    print(f"wall time {time.perf_counter() - start:.0f} s")
    for r in results:
        if not r.ok:
            print(f"\n{r.setting} / {r.label}: FAILED\n{r.error}")

    print(
        "\nerrors |x - x_d(t)| in mm; times in s; torques N·m; f_dom Hz. last = last circle period "
        f"(4π s); 2-end = [2 s, end]; 2-t1 = [2 s, 8.5 s) (before the push); hf = content > {HF_CUTOFF_HZ:g} Hz "
        "(last period); conds = required conditions (34), (62b), (62c)\n"
    )
    print(table(results, reports))
    print("\n## Verdicts vs the paper")
    for s, line in verdicts(results, reports).items():
        print(f"- {s}: {line}")
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
