"""The bugs the reviews of rounds 2, 3 and 5 seeded by hand that the suite once missed, applied
one at a time to the working tree (and restored): each must make the fast tests fail.

    .venv/bin/python tests/seeded_bugs.py
"""
import pathlib
import subprocess
import sys

R = pathlib.Path(__file__).resolve().parents[1]
bugs = [
 ("rundir in place", "cddr_mj/core/rundir.py", 'self.path = out / f".{name}.partial"', 'self.path = out / name'),
 ("kv 200", "cddr_mj/model/config.py", '"kv": rob.kv if rob.kv is not None else 100.0', '"kv": rob.kv if rob.kv is not None else 200.0'),
 ("slack flipped", "cddr_mj/analysis/metrics.py", "return np.asarray(tension) < SLACK_TENSION", "return np.asarray(tension) > SLACK_TENSION"),
 ("no feed-forward", "cddr_mj/control/controllers.py", 'return pd_dot + self.params.lam * e + self.switching', 'return 0 * pd_dot + self.params.lam * e + self.switching'),
 ("deltas swapped", "cddr_mj/core/paperdata.py", 'DELTAS = (("Δ1 %", "smc", "fuzzy_smc"), ("Δ2 %", "pi", "fuzzy_smc"))', 'DELTAS = (("Δ1 %", "pi", "fuzzy_smc"), ("Δ2 %", "smc", "fuzzy_smc"))'),
 ("rms as mean", "cddr_mj/analysis/metrics.py", '"rms_deviation": float(np.sqrt(np.mean(dev**2)))', '"rms_deviation": float(np.mean(dev))'),
 ("target (0.2, 0.2)", "cddr_mj/control/references.py", 'option((0.2, -0.2), "--target"', 'option((0.2, 0.2), "--target"'),
 ("table 1 two cells", "cddr_mj/control/fuzzy.py", '("NB", "NM", "NM", "NS", "ZE", "PS", "PM"),  # ∫e = NS', '("NB", "NM", "NS", "NS", "ZE", "PS", "PM"),  # ∫e = NS'),
 # round 3 (tests/test_regressions.py)
 ("body-frame omega", "cddr_mj/sim/plants.py", 'np.einsum("...ij,...j->...i", R, qvel[..., 3:6])], axis=-1)', 'qvel[..., 3:6]], axis=-1)'),
 ("home: the box centre", "cddr_mj/model/robot.py", "home = tuple(A.mean(axis=0)[:npos])", "home = tuple(((A.min(axis=0) + A.max(axis=0)) / 2)[:npos])"),
 ("one noise seed", "cddr_mj/studies/draws.py", "np.random.default_rng([spec.seed, sample, 1])", "np.random.default_rng([spec.seed, 0, 1])"),
 ("band per cable", "cddr_mj/studies/envs.py", "band = float(np.mean(out[1:].any(axis=1)))", "band = float(np.mean(out[1:]))"),
 ("sampled Δ from dense", "cddr_mj/outputs/tables.py", '[fmt(d, ".2f") for d in deltas(vals)]', '[fmt(d, ".2f") for d in deltas({c: plant_metrics[c]["ise"][a] for c in ctrls})]'),
 ("batch infeasible", "cddr_mj/sim/plants.py", "t_des[i] = pl._setpoint(bool(d.feasible[j]), d.t[j])", "t_des[i] = pl._setpoint(True, d.t[j])"),
 # round 5 (issue 42: no test noticed which policy ran where no distribution exists)
 ("unserved clipped, not held", "cddr_mj/control/model_based.py", "t = np.where(ok[..., None], t, last)", "t = np.where(ok[..., None], t, np.clip(t, lo, hi))"),
 ("unserved clipped, not nearest", "cddr_mj/control/model_based.py", "t = nearest(W_ahead, w, lo, hi, M)", "t = np.clip(t, lo, hi)"),
]
tests = ["tests/test_unserved.py", "tests/test_regressions.py", "tests/test_oracles.py", "tests/test_paper_values.py", "tests/test_fuzzy.py", "tests/test_cli.py", "tests/test_closed_loop.py::test_controller_laws_by_hand"]
survived = 0
for name, f, a, b in bugs:
    p = R / f; s = p.read_text()
    assert a in s, name
    p.write_text(s.replace(a, b, 1))
    try:
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-m", "not slow", "-p", "no:cacheprovider", *tests], cwd=R, capture_output=True, text=True, timeout=600)
        line = [l for l in r.stdout.splitlines() if "passed" in l or "failed" in l][-1:] 
        print(f"{name:22s} {'KILLED' if r.returncode else 'SURVIVED'}  {line}", flush=True)
        survived += r.returncode == 0
    finally:
        p.write_text(s)
print(f"{len(bugs) - survived} of {len(bugs)} seeded bugs killed")
sys.exit(1 if survived else 0)
