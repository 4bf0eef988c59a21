"""Stability study of section 2.3.3 and the non-linear laws of section 5.2.

Writes: root contours, i.e. the root loci over K = 2 v0 for several lambda, one panel per
(n, T) (Figs. 2.10-2.18, root_contours.png; Fig. 2.8 with the fast motor pole,
root_contour_full.png), with the stable K range, j-axis crossing and damping at K = 5 of every
(n, T, lambda) (gain_ranges.csv), the block-diagram readings checked against the quoted
0 < K < 23.56 (readings.csv; the model's value, the nearest reading's and the transport delay
that would reproduce it are printed), lambda maximising K/Ts (best_lambda.csv), the K/Ts
surface (Fig. 2.9), the inner-loop step response (Fig. 2.7), the eq. 2.3 velocity profile
against eq. 2.17's impulse-train response, and the chapter-5 phase plane with its
describing-function prediction (nonlinear.csv).
"""

from __future__ import annotations

from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bcirun.cli import RunOutputs  # noqa: E402
from bcirun.tables import markdown_table  # noqa: E402
from system.control.brain_controller import (  # noqa: E402
    BrainControllerParams,
    mental_tf,
    velocity_profile,
)
from system.control.nonlinear import (  # noqa: E402
    relay_deadzone_law,
    relay_limit_cycle,
    saturation_law,
    saturation_slope_limit,
    simulate_law,
)
from system.control.plant import inner_loop_tf  # noqa: E402
from system.control.stability import (  # noqa: E402
    CLOSEST_READING,
    DECAY_GRID,
    MODEL_READING,
    best_decay,
    block_diagram_readings,
    closed_loop,
    delay_reproducing,
    k_over_ts,
    least_damping,
    outer_open_loop,
    root_contour,
    root_locus,
    stability_boundary,
)

NS, TS = (1, 3, 5), (1.0, 2.0, 3.0)
DECAYS = DECAY_GRID
CONTOUR_DECAYS = (0.1, 0.5, 1.0, 2.0, 3.0)  # one root locus per lambda in each panel
NOMINAL_K = 5.0  # loop gain of the lambda sweep (inside every stable range of the grid)
THESIS_EXAMPLE_K = 23.56  # section 2.3.3, n=3, T=1, lambda=0.5
PERCEPTION_DELAY_S = 0.367 + 0.108  # Table 2.6 mean P300 latency + Table 2.5 P300 CT


def save(fig: plt.Figure, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def draw_root_contour(ax: plt.Axes, n: int, t: float) -> list[dict]:
    """Root loci over K in [0, 1.5 K_max] for each lambda and the lambda sweep at K = 5 (grey).

    Stars: the j-axis crossing at K_max; crosses: open-loop poles; circles: zeros.
    """
    cmap = plt.get_cmap("viridis")
    rows = []
    for i, lam in enumerate(CONTOUR_DECAYS):
        p = BrainControllerParams(n, t, lam)
        k_max, w = stability_boundary(outer_open_loop(p))
        loci = root_locus(p, np.linspace(0.0, 1.5 * k_max, 400))
        color = cmap(i / (len(CONTOUR_DECAYS) - 1))
        ax.plot(loci.real, loci.imag, color=color, lw=1)
        ax.plot([], [], color=color, label=f"lambda={lam:g}: K<{k_max:.1f}")
        ax.plot(loci[0].real, loci[0].imag, "x", color=color)
        ax.plot([0, 0], [w, -w], "*", color=color, ms=9)
        damping = least_damping(closed_loop(p, NOMINAL_K).poles())
        rows.append(
            {
                "n": n,
                "T_s": t,
                "lambda": lam,
                "K_max": round(k_max, 3),
                "crossing_rad_s": round(w, 3),
                f"damping_at_K{NOMINAL_K:g}": round(damping, 3),
            }
        )
    zeros = outer_open_loop(BrainControllerParams(n, t, CONTOUR_DECAYS[0])).zeros()
    ax.plot(zeros.real, zeros.imag, "o", mfc="none", color="k")
    sweep = root_contour(BrainControllerParams(n, t, DECAYS[0]), DECAYS, NOMINAL_K)
    ax.plot(sweep.real.ravel(), sweep.imag.ravel(), ".", color="grey", ms=3)
    ax.axvline(0, color="k", lw=0.5)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_title(f"n={n}, T={t:g} s")
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.legend(fontsize=7, loc="upper left")
    return rows


def root_contours(out: Path) -> list[dict]:
    """Figs. 2.10-2.18 (fast motor pole left out, as in the thesis) and Fig. 2.8 (full view);
    the gain range rows of every (n, T, lambda)."""
    fig, axes = plt.subplots(3, 3, figsize=(15, 13))
    rows = []
    for i, n in enumerate(NS):
        for j, t in enumerate(TS):
            rows += draw_root_contour(axes[i, j], n, t)
            axes[i, j].set_xlim(-8, 3)
            axes[i, j].set_ylim(-9, 9)
    fig.suptitle(
        f"Root contours: loci over K = 2 v0 per lambda; grey: poles at K = {NOMINAL_K:g} for "
        f"lambda {DECAYS[0]:g}-{DECAYS[-1]:g}"
    )
    save(fig, out / "root_contours.png")
    fig, ax = plt.subplots(figsize=(8, 6))
    draw_root_contour(ax, 3, 1.0)
    fast = outer_open_loop(BrainControllerParams(3, 1.0, 0.5)).poles().real.min()
    ax.plot(fast, 0, "s", ms=14, mfc="none", color="red", label=f"motor pole {fast:.1f}")
    ax.set_xlim(-20, 3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Root loci of the complete system, n=3, T=1 s, increasing lambda (Fig. 2.8)")
    save(fig, out / "root_contour_full.png")
    return rows


def k_over_ts_surface(out: Path, v0: float, rule: str) -> list[dict]:
    """Fig. 2.9: K/Ts over (lambda, n) for each T, and the maximising lambda per (n, T)."""
    n_grid = np.arange(1, 6)
    rows = []
    fig = plt.figure(figsize=(15, 4.5))
    for j, t in enumerate(TS):
        z = np.array(
            [
                [k_over_ts(BrainControllerParams(int(n), t, lam), v0, rule)[2] for lam in DECAYS]
                for n in n_grid
            ]
        )
        ax = fig.add_subplot(1, 3, j + 1, projection="3d")
        lam_m, n_m = np.meshgrid(DECAYS, n_grid)
        ax.plot_surface(lam_m, n_m, z, cmap="viridis")
        ax.set_xlabel("lambda")
        ax.set_ylabel("n")
        ax.set_zlabel("K/Ts", labelpad=10)
        ax.set_title(f"T = {t:g} s (K: {rule}, v0 = {v0:g})")
        for n in NS:
            lam, ratios = best_decay(n, t, DECAYS, v0, rule)
            rows.append({"n": n, "T_s": t, "lambda_star": lam, "K_over_Ts": round(ratios.max(), 4)})
    save(fig, out / "k_over_ts_surface.png")
    return rows


def inner_step_and_profiles(out: Path) -> None:
    """Fig. 2.7 (inner velocity loop step response) and the eq. 2.3 velocity profile against
    eq. 2.17 driven by the P300 impulse train."""
    t = np.linspace(0, 3, 601)
    resp = ct.step_response(inner_loop_tf(), T=t)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    axes[0].plot(resp.time, resp.outputs)
    axes[0].set_title("Inner velocity loop step response (Fig. 2.7)")
    axes[0].set_xlabel("time (s)")
    p = BrainControllerParams(3, 1.0, 0.5)
    tt = np.linspace(0, 4, 4001)
    axes[1].plot(tt, velocity_profile(tt, 1.0, p), label="eq. 2.3 / Algorithm 1")
    # eq. 2.17 driven by the P300 impulse train of eq. 2.6 (impulses as unit-area pulses)
    x = np.zeros_like(tt)
    for k in range(1, p.n + 1):
        x[np.searchsorted(tt, (k - 1) * p.t1_s)] = (-1) ** k / (tt[1] - tt[0])
    y = ct.forced_response(mental_tf(1.0, p), T=tt, U=x).outputs
    axes[1].plot(tt, y, "--", label="G(s) of eq. 2.17, impulse-train input")
    axes[1].set_title("Velocity profile, n=3, T=1 s, lambda=0.5, v0=1")
    axes[1].set_xlabel("time (s)")
    axes[1].legend()
    save(fig, out / "step_and_velocity_profile.png")


def nonlinear_study(out: Path) -> list[dict]:
    """Chapter 5's laws in the phase plane: the describing function's prediction of a limit
    cycle against the simulated amplitude (Fig. phase_plane.png)."""
    rows = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for gain, dz in ((0.2, 0.05), (0.5, 0.05), (1.0, 0.05)):
        tr = simulate_law(relay_deadzone_law(gain, dz), 1.0, PERCEPTION_DELAY_S, 40.0)
        lc = relay_limit_cycle(gain, dz, PERCEPTION_DELAY_S)
        tail = tr.error_rad[-1500:]
        rows.append(
            {
                "law": "relay+deadzone (5.1-5.3)",
                "K": gain,
                "delta": dz,
                "alpha": "",
                "predicted_oscillation": lc.oscillates,
                "predicted_amplitude_rad": round(lc.amplitude_rad, 4),
                "simulated_amplitude_rad": round((tail.max() - tail.min()) / 2, 4),
            }
        )
        axes[0].plot(tr.error_rad, tr.error_rate_rad_s, lw=0.8, label=f"K={gain}, delta={dz}")
    alpha_max = saturation_slope_limit(PERCEPTION_DELAY_S)
    for alpha in (0.5 * alpha_max, 1.2 * alpha_max):
        tr = simulate_law(saturation_law(alpha, 0.5, 0.2), 1.0, PERCEPTION_DELAY_S, 40.0)
        tail = tr.error_rad[-1500:]
        rows.append(
            {
                "law": "saturation (5.4-5.6)",
                "K": 0.5,
                "delta": 0.2,
                "alpha": round(alpha, 3),
                "predicted_oscillation": alpha > alpha_max,
                "predicted_amplitude_rad": "",
                "simulated_amplitude_rad": round((tail.max() - tail.min()) / 2, 4),
            }
        )
        axes[1].plot(tr.error_rad, tr.error_rate_rad_s, lw=0.8, label=f"alpha={alpha:.2f}")
    for ax, title in zip(
        axes,
        ("Law 1: relay with dead zone", f"Law 2: saturation, alpha_max={alpha_max:.2f}"),
        strict=True,
    ):
        ax.set_xlabel("error e (rad)")
        ax.set_ylabel("de/dt (rad/s)")
        ax.set_title(f"{title}, delay {PERCEPTION_DELAY_S:.3f} s")
        ax.legend()
    save(fig, out / "phase_plane.png")
    return rows


def stability_study(out: Path, v0: float = 2.5, rule: str = "loop") -> RunOutputs:
    """Every figure of the module docstring written into ``out``, and its tables.

    Parameters
    ----------
    out : Path
        Folder of the figures.
    v0 : float
        v0 of the K/Ts surface (K = 2 v0).
    rule : str
        What K means in the K/Ts surface (one of ``system.control.stability.K_READINGS``).

    Returns
    -------
    RunOutputs
        ``readings.csv``, ``gain_ranges.csv``, ``best_lambda.csv``, ``nonlinear.csv`` and
        ``stability.md`` (printed).
    """
    out.mkdir(parents=True, exist_ok=True)
    example = BrainControllerParams(3, 1.0, 0.5)
    readings = [
        {"reading": k, "K_max": round(v, 3), "thesis_K_max": THESIS_EXAMPLE_K}
        for k, v in block_diagram_readings(example).items()
    ]
    ranges = root_contours(out)
    best = k_over_ts_surface(out, v0, rule)
    inner_step_and_profiles(out)
    nonlin = nonlinear_study(out)
    by_name = {r["reading"]: r["K_max"] for r in readings}
    lambdas = [f"lambda={lam}" for lam in CONTOUR_DECAYS]
    damping = f"damping_at_K{NOMINAL_K:g}"

    def cells(n: int, t: float, cell) -> list:
        return [n, f"{t:g}", *[cell(r) for r in ranges if r["n"] == n and r["T_s"] == t]]

    text = [
        "## Stable range 0 < K < K_max, n=3, T=1, lambda=0.5 (thesis: 23.56)\n",
        f"- model (Fig. 2.6 as specified): K_max = {by_name[MODEL_READING]}",
        f"- nearest single reading ({CLOSEST_READING}): K_max = {by_name[CLOSEST_READING]}",
        f"- a transport delay of {delay_reproducing(example, THESIS_EXAMPLE_K):.3f} s added to "
        f"the model loop reproduces {THESIS_EXAMPLE_K} (a fitted value, not a reading)\n",
        markdown_table(["reading of Fig. 2.6", "K_max", "thesis"],
                       [[r["reading"], r["K_max"], r["thesis_K_max"]] for r in readings]),
        "\n## K_max over (n, T, lambda)\n",
        markdown_table(["n", "T s", *lambdas],
                       [cells(n, t, lambda r: r["K_max"]) for n in NS for t in TS]),
        "\n## Root contours: j-axis crossing w (rad/s) at K_max / least damping ratio at "
        f"K = {NOMINAL_K:g}\n",
        markdown_table(["n", "T s", *lambdas],
                       [cells(n, t, lambda r: f"{r['crossing_rad_s']} / {r[damping]}")
                        for n in NS for t in TS]),
        f"\n## lambda maximising K/Ts (K: {rule}, v0 = {v0:g})\n",
        markdown_table(["n", "T s", "lambda*", "K/Ts"],
                       [[r["n"], f"{r['T_s']:g}", r["lambda_star"], r["K_over_Ts"]]
                        for r in best]),
        "\n## Chapter 5 laws: describing function vs simulation\n",
        markdown_table(["law", "K", "delta", "alpha", "DF predicts oscillation",
                        "DF amplitude", "simulated"],
                       [[r["law"], r["K"], r["delta"], r["alpha"], r["predicted_oscillation"],
                         r["predicted_amplitude_rad"], r["simulated_amplitude_rad"]]
                        for r in nonlin]),
    ]
    md = "\n".join(text)
    return RunOutputs(tables={"readings.csv": readings, "gain_ranges.csv": ranges,
                              "best_lambda.csv": best, "nonlinear.csv": nonlin},
                      texts={"stability.md": md + "\n"}, printed=md)
