# %% [markdown]
# # Identification on CWRU records, recovery of known parameters, and a budget comparison
#
# 1. **Real data.** Identify the model on the CWRU normal baseline (decimated to 12 kHz)
#    and on an outer- and an inner-race record at 0 hp: a particle swarm on the thesis's
#    feature loss, then gradient refinement of the spectral loss through the simulation.
#    The characteristic-frequency accuracy is reported before (default parameters) and
#    after identification, with simulated vs measured envelope spectra and waveforms.
# 2. **Recovery.** A record simulated with known, non-default parameters is identified.
#    The relative error is reported per parameter, with the resonance each implies.
# 3. **Budget.** Swarm + refinement against gradient descent alone from random starts,
#    at an equal number of simulations: loss against simulations spent.
#
#     python experiments/identify_cwru.py --out out/identify_cwru
#
# `SMOKE_TEST=1` shrinks every size (used by the tests).

# %%
import argparse
import json
import os
import pathlib

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import save_figure, write_text  # noqa: E402
from jaxbearing.identification._identify import DEFAULT_FREE  # noqa: E402


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
RECORDS = ("normal_baseline/normal_0_97.mat", "12k_drive_end/12k_Drive_End_OR007@6_0_130.mat",
           "12k_drive_end/12k_Drive_End_IR007_0_105.mat")
FAULT = {"outer_race": jb.OuterRaceFault, "inner_race": jb.InnerRaceFault}
WIDTH = 0.02
FS = 12_000.0


def _template(geometry, fault_kind):
    faults = (FAULT[fault_kind](width=WIDTH, depth=5e-6),) if fault_kind in FAULT else ()
    return jb.BearingModel(geometry, jb.ModelParameters.for_bearing(geometry), faults,
                           jb.Smoothing(0.05))


def _target_hz(geometry, fault_kind, fr):
    order = {"outer_race": geometry.bpfo_order, "inner_race": geometry.bpfi_order}.get(
        fault_kind, geometry.bpfo_order)
    return float(order * fr)


def _line_accuracy(model, rpm, fault_kind, geometry, duration, key):
    if fault_kind not in FAULT:
        return None, None
    sig = jb.simulate(model, jb.OperatingConditions.from_rpm(rpm), duration=duration, fs=FS,
                      key=key, config=jb.SimulationConfig(dt_max=4e-6))
    res = jb.diagnose(sig.acceleration, FS, rpm / 60, geometry)
    ev = res.evidence[fault_kind]
    return float(jb.frequency_accuracy(ev["first_line_hz"], ev["theoretical_hz"])), sig


def real_records(data, sizes, key):
    out = {}
    for rel in RECORDS:
        rec = jb.load_cwru(data / "cwru" / rel)
        x = rec.signal
        if rec.fs != FS:  # the 48 kHz normal baseline
            x = np.asarray(jb.decimate(jnp.asarray(x), int(rec.fs // FS)))
        geometry = jb.get_bearing(rec.bearing)
        fr = rec.rpm / 60
        diag = jb.diagnose(x, FS, fr, geometry)
        kind = rec.label
        template = _template(geometry, kind)
        names = [n for n in DEFAULT_FREE if template.faults or n != "depth"]
        k_prob, k_id, k_acc, key = jax.random.split(key, 4)
        problem = jb.make_problem(template, jb.OperatingConditions.from_rpm(rec.rpm), x, FS,
                                  band=diag.band_hz, target_hz=_target_hz(geometry, kind, fr),
                                  names=names, duration=sizes["duration"], key=k_prob)
        result = jb.identify(problem, key=k_id, n_particles=sizes["particles"],
                             n_iterations=sizes["iterations"],
                             refine_steps=sizes["refine"])
        identified = problem.model_at(np.array([result.parameters[n] for n in names]))
        acc_before, _ = _line_accuracy(template, rec.rpm, kind, geometry, sizes["check"],
                                       k_acc)
        acc_after, sim = _line_accuracy(identified, rec.rpm, kind, geometry,
                                        sizes["check"], k_acc)
        if sim is None:  # the normal record: no fault line to check, still a waveform
            sim = jb.simulate(identified, jb.OperatingConditions.from_rpm(rec.rpm),
                              duration=sizes["check"], fs=FS, key=k_acc,
                              config=jb.SimulationConfig(dt_max=4e-6))
        out[pathlib.Path(rel).name] = {
            "label": kind, "rpm": rec.rpm, "band_hz": list(diag.band_hz),
            "parameters": result.parameters,
            "resonance_hz": float(identified.linear_modes_hz()["pedestal_resonator_y"][1]),
            "loss_swarm": result.loss_swarm, "loss_refined": result.loss_refined,
            "feature_loss_swarm": result.feature_loss_swarm,
            "feature_loss_refined": result.feature_loss_refined,
            "simulations": result.simulations,
            "accuracy_before_percent": acc_before, "accuracy_after_percent": acc_after,
            "history_best": result.history_best.tolist(),
            "_plot": (x, sim, diag, geometry, fr),
        }
    return out


def recovery(sizes, key):
    geometry = jb.get_bearing("cwru-6205-de")
    rpm = 1797.0
    truth_params = jb.ModelParameters.from_dict(
        {"kb": 7e9, "c": 2e-6}, base=jb.ModelParameters.for_bearing(geometry).with_resonance(
            3500.0))
    truth = {"kr": float(truth_params.kr), "cr": float(truth_params.cr), "kb": 7e9,
             "c": 2e-6, "depth": 3e-6}
    model = jb.BearingModel(geometry, truth_params,
                            (jb.OuterRaceFault(width=WIDTH, depth=truth["depth"]),),
                            jb.Smoothing(0.05))
    k_meas, k_prob, k_id = jax.random.split(key, 3)
    op = jb.OperatingConditions.from_rpm(rpm)
    measured = jb.simulate(model, op, duration=sizes["check"], fs=FS, key=k_meas,
                           noise_std=0.05, config=jb.SimulationConfig(dt_max=4e-6))
    problem = jb.make_problem(_template(geometry, "outer_race"), op, measured.acceleration_g,
                              FS, band=(2500.0, 4500.0), target_hz=float(geometry.bpfo(rpm / 60)),
                              duration=sizes["duration"], key=k_prob)
    result = jb.identify(problem, key=k_id, n_particles=sizes["particles"],
                         n_iterations=sizes["iterations"], refine_steps=sizes["refine"])
    found = problem.model_at(np.array([result.parameters[n] for n in problem.names]))
    rows = {n: {"true": truth[n], "identified": result.parameters[n],
                "relative_error": result.parameters[n] / truth[n] - 1} for n in problem.names}
    f_true = float(model.linear_modes_hz()["pedestal_resonator_y"][1])
    f_found = float(found.linear_modes_hz()["pedestal_resonator_y"][1])
    zeta_true = truth["cr"] / (2 * np.sqrt(truth["kr"] * float(truth_params.mr)))
    zeta_found = result.parameters["cr"] / (2 * np.sqrt(result.parameters["kr"] *
                                                        float(truth_params.mr)))
    return {"parameters": rows, "resonance_hz": {"true": f_true, "identified": f_found},
            "resonance_damping_ratio": {"true": zeta_true, "identified": zeta_found},
            "loss_swarm": result.loss_swarm, "loss_refined": result.loss_refined,
            "feature_loss_swarm": result.feature_loss_swarm,
            "feature_loss_refined": result.feature_loss_refined,
            "simulations": result.simulations, "_problem": problem,
            "_history": result.history_best}


def budget_comparison(problem, swarm_history, sizes, key):
    """At the budget `identify` spent (swarm + refinement, one simulation per gradient
    step): CMA-ES (evosax) on the same feature loss, and gradient descent alone (Adam on
    the spectral loss) from random starts. Returns best-so-far curves against
    simulations, and both losses at each method's final point."""
    import equinox as eqx
    import optax

    budget = sizes["particles"] * (sizes["iterations"] + 1) + sizes["refine"]
    to_x, _ = problem.unit_box()
    d = len(problem.names)
    spectral_vg = eqx.filter_jit(jax.value_and_grad(lambda z: problem.refine_loss(to_x(z))))
    both = eqx.filter_jit(lambda z: (problem.swarm_loss(to_x(z)), problem.refine_loss(to_x(z))))
    out = {"budget": budget}
    # CMA-ES
    try:
        from evosax.algorithms import CMA_ES
    except ImportError:
        out["cma_es"] = None
    else:
        pop = 4 + int(3 * np.log(d))
        es = CMA_ES(population_size=pop, solution=jnp.zeros(d))
        params = es.default_params
        k_init, key = jax.random.split(key)
        state = es.init(k_init, jnp.full(d, 0.5), params)
        evaluate = eqx.filter_jit(jax.vmap(lambda z: problem.swarm_loss(to_x(z))))
        best, curve, spent = np.inf, [], 0
        best_z = jnp.full(d, 0.5)
        while spent + pop <= budget:
            k1, k2, key = jax.random.split(key, 3)
            z, state = es.ask(k1, state, params)
            f = evaluate(z)
            state, _ = es.tell(k2, z, f, state, params)
            spent += pop
            i = int(jnp.argmin(f))
            if float(f[i]) < best:
                best, best_z = float(f[i]), jnp.clip(z[i], 0, 1)
            curve.append((spent, best))
        fl, sl = both(best_z)
        out["cma_es"] = {"population": pop, "curve": curve, "feature_loss": float(fl),
                         "spectral_loss": float(sl)}
    # Gradient only, random starts.
    starts = 3
    steps = budget // starts
    opt = optax.adam(0.02)
    runs = []
    for k in jax.random.split(key, starts):
        z = jax.random.uniform(k, (d,))
        state = opt.init(z)
        curve, best = [], np.inf
        best_z = z
        for i in range(steps):
            value, grad = spectral_vg(z)
            if float(value) < best:
                best, best_z = float(value), z
            curve.append((i + 1, best))
            updates, state = opt.update(grad, state)
            z = jnp.clip(optax.apply_updates(z, updates), 0, 1)
        fl, sl = both(best_z)
        runs.append({"curve": curve, "feature_loss": float(fl), "spectral_loss": float(sl)})
    out["gradient_only"] = {"starts": starts, "steps_per_start": steps, "runs": runs}
    out["swarm_curve"] = [(sizes["particles"] * (i + 1), float(v))
                          for i, v in enumerate(swarm_history)]
    return out


def main(*, data=pathlib.Path("../shared/data"), out=pathlib.Path("out/identify_cwru"),
         seed: int = 0, particles=25, iterations=10, refine=10, duration=0.2, plot=True):
    jax.config.update("jax_enable_x64", True)
    sizes = {"particles": particles, "iterations": iterations, "refine": refine,
             "duration": duration, "check": 1.0}
    if SMOKE_TEST:
        sizes = {"particles": 4, "iterations": 1, "refine": 1, "duration": 0.1, "check": 0.5}
    out.mkdir(parents=True, exist_ok=True)
    k_real, k_rec, k_budget = jax.random.split(jax.random.key(seed), 3)
    real = real_records(pathlib.Path(data), sizes, k_real)
    rec = recovery(sizes, k_rec)
    budget = budget_comparison(rec["_problem"], rec["_history"], sizes, k_budget)
    budget["swarm_plus_refinement"] = {"feature_loss": rec["feature_loss_refined"],
                                       "spectral_loss": rec["loss_refined"]}

    if plot:
        fig, axes = plt.subplots(len(real), 2, figsize=(13, 3.2 * len(real)),
                                 constrained_layout=True, squeeze=False)
        for row, (name, r) in zip(axes, real.items()):
            x, sim, diag, geometry, fr = r["_plot"]
            span = int(0.1 * FS)
            t = np.arange(span) / FS
            s = np.asarray(sim.acceleration_g)
            row[0].plot(t, x[:span] / np.max(np.abs(x[:span])), lw=0.5, color="k",
                        label="measured")
            row[0].plot(t, s[:span] / np.max(np.abs(s[:span])) - 2.2, lw=0.5,
                        color="tab:red", label="identified model (offset)")
            row[0].set_title(f"{name}: waveforms, each normalised", fontsize=9)
            row[0].legend(fontsize=7, loc="upper right")
            for sig, color, lab in ((x, "k", "measured"), (s, "tab:red", "identified")):
                f, a = jb.squared_envelope_spectrum(sig, FS, diag.band_hz)
                a = np.asarray(a)
                keep = (f > 2) & (f < 550)
                row[1].plot(f[keep], a[keep] / a[keep].max(), lw=0.6, color=color,
                            label=lab, alpha=0.8)
            row[1].set_title(f"squared envelope spectra, band {diag.band_hz[0]:.0f}-"
                             f"{diag.band_hz[1]:.0f} Hz (normalised)", fontsize=9)
            row[1].legend(fontsize=7)
        save_figure(fig, out / "identified_vs_measured.png", dpi=90)
        plt.close(fig)
        fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4), constrained_layout=True)
        sw = np.asarray(budget["swarm_curve"])
        ax0.semilogy(sw[:, 0], sw[:, 1], "o-", label="particle swarm")
        if budget["cma_es"]:
            cm = np.asarray(budget["cma_es"]["curve"])
            ax0.semilogy(cm[:, 0], cm[:, 1], "s-", label="CMA-ES (evosax)")
        ax0.set_xlabel("simulations spent")
        ax0.set_ylabel("feature loss (best so far)")
        ax0.set_title("derivative-free, thesis feature loss")
        ax0.legend(fontsize=8)
        for j, run in enumerate(budget["gradient_only"]["runs"]):
            c = np.asarray(run["curve"])
            ax1.semilogy(c[:, 0], c[:, 1], lw=0.9, label=f"Adam from random start {j + 1}")
        ax1.axhline(rec["loss_refined"], color="k", ls="--",
                    label="swarm + refinement (final)")
        ax1.set_xlabel("simulations spent (one per gradient step)")
        ax1.set_ylabel("spectral loss (best so far)")
        ax1.set_title(f"gradient only, same budget ({budget['budget']})")
        ax1.legend(fontsize=7)
        save_figure(fig, out / "budget.png", dpi=100)
        plt.close(fig)
    for r in real.values():
        r.pop("_plot")
    rec.pop("_problem")
    rec.pop("_history")
    result = {"sizes": sizes, "records": real, "recovery": rec, "budget": budget}
    write_text(out / "results.json", json.dumps(result, indent=2, default=float))
    lines = ["| record | resonance (Hz) | loss swarm -> refined | feature loss | accuracy before"
             " -> after (%) | simulations |", "|---|---|---|---|---|---|"]
    for name, r in real.items():
        acc = ("-" if r["accuracy_before_percent"] is None else
               f"{r['accuracy_before_percent']:.3f} -> {r['accuracy_after_percent']:.3f}")
        lines.append(f"| {name} | {r['resonance_hz']:.0f} | {r['loss_swarm']:.4f} -> "
                     f"{r['loss_refined']:.4f} | {r['feature_loss_swarm']:.4f} -> "
                     f"{r['feature_loss_refined']:.4f} | {acc} | {r['simulations']} |")
    lines += ["", "Recovery of known parameters:", "",
              "| parameter | true | identified | relative error |", "|---|---|---|---|"]
    for n, r in rec["parameters"].items():
        lines.append(f"| {n} | {r['true']:.4g} | {r['identified']:.4g} | "
                     f"{100 * r['relative_error']:+.1f} % |")
    f_true, f_found = rec["resonance_hz"]["true"], rec["resonance_hz"]["identified"]
    lines.append(f"| resonance (Hz) | {f_true:.0f} | {f_found:.0f} | "
                 f"{100 * (f_found / f_true - 1):+.1f} % |")
    lines += ["", f"Equal budget, {budget['budget']} simulations (feature loss / spectral "
              "loss at each method's final point):", "",
              "| method | feature loss | spectral loss |", "|---|---|---|",
              f"| swarm + refinement | {budget['swarm_plus_refinement']['feature_loss']:.4f} | "
              f"{budget['swarm_plus_refinement']['spectral_loss']:.4f} |"]
    if budget["cma_es"]:
        lines.append(f"| CMA-ES (evosax, population {budget['cma_es']['population']}) | "
                     f"{budget['cma_es']['feature_loss']:.4f} | "
                     f"{budget['cma_es']['spectral_loss']:.4f} |")
    for j, run in enumerate(budget["gradient_only"]["runs"]):
        lines.append(f"| gradient only, start {j + 1} ({budget['gradient_only']['steps_per_start']}"
                     f" steps) | {run['feature_loss']:.4f} | {run['spectral_loss']:.4f} |")
    write_text(out / "results.md", "\n".join(lines) + "\n")
    return result


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="Identification on CWRU records.")
    ap.add_argument("--data", type=pathlib.Path,
                    default=pathlib.Path(os.environ.get("JAXBEARING_DATA", "../shared/data")))
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/identify_cwru"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--particles", type=int, default=25)
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--refine", type=int, default=10)
    a = ap.parse_args()
    main(data=a.data, out=a.out, seed=a.seed, particles=a.particles,
         iterations=a.iterations, refine=a.refine)
    print((a.out / "results.md").read_text())
