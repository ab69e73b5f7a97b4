"""The paper sweep: report contents, delay margins, and the dask executor."""

import csv
import json
import math

import pytest

from fo_quad_sim import cli
from fo_quad_sim.study.margins import delay_margin
from fo_quad_sim.study.sweep import grid_runs, run_specs


def test_grids_have_the_papers_run_counts():
    one = ("rbf_adfobc",)
    assert [len(grid_runs(g, rbf=one)) for g in "ABCD"] == [28, 14, 28, 12]
    assert len({(s.controller, s.beta, s.payload, s.tau) for s in grid_runs("ABCD", rbf=one)}) == 78  # C/D share 4
    # by default both RBF-ADFOBC variants run: ours and stable, each on every RBF-ADFOBC cell
    assert [len(grid_runs(g)) for g in "ABCD"] == [56, 28, 56, 16]
    both = grid_runs("ABCD")
    assert {s.scenario().gains.get("variant") for s in both if s.controller.startswith("rbf")} == {None, "stable"}


def test_small_grid_report_has_every_table_and_figure(tmp_path, capsys):
    out = tmp_path / "rep"
    assert cli.main(["paper", "--grids", "D", "--duration", "2", "--out", str(out), "--no-margins",
                     "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    files = sorted(p.name for p in out.iterdir())
    assert files == ["fig10_grid_d_controls.png", "fig9_grid_d_tracks.png", "report.md", "results.json",
                     "table19.csv", "table20.csv"]
    text = (out / "report.md").read_text()
    assert "## Table 19" in text and "## Table 20" in text and "0.5155" in text   # published value beside ours
    assert any("32 %" in c for c in obj["claims"])
    with open(out / "table19.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    for row in rows:
        pl, tau = (float(v) for v in row["payload, tau"].split(","))
        for c in ("fopid", "lqr", "rbf_adfobc"):
            run = obj["runs"][f"D/{c}/0.5/{pl:g}/{tau:g}"]
            assert float(row[c]) == pytest.approx(run["rmse"], rel=1e-12)   # the JSON matches the table
    assert json.loads((out / "results.json").read_text())["runs"] == obj["runs"]


@pytest.mark.parametrize("true_margin", [0.0, 0.0007, 0.0737, 0.2, 0.4999])
def test_margin_bisection_synthetic(true_margin):
    calls = []

    def ok(tau):
        calls.append(tau)
        return tau <= true_margin + 1e-12

    m = delay_margin(ok, resolution=1e-3, hi=0.5)
    assert m == pytest.approx(math.floor(true_margin * 1000 + 1e-9) / 1000, abs=1e-12)
    assert len(calls) <= 12   # bisection, not a scan
    assert delay_margin(lambda tau: False) is None
    assert delay_margin(lambda tau: True, hi=0.3) == pytest.approx(0.3)
    # Batched rounds: P delays per call, the same answer in far fewer rounds.
    rounds = []

    def ok_many(taus):
        rounds.append(list(taus))
        return [t <= true_margin + 1e-12 for t in taus]

    assert delay_margin(ok_many, resolution=1e-3, hi=0.5, probes=22) == pytest.approx(m, abs=1e-12)
    assert len(rounds) <= 3 and all(len(r) <= 22 for r in rounds)
    assert all(b > a for r in rounds for a, b in zip(r, r[1:]))   # increasing, no repeats


@pytest.mark.slow
def test_lqr_margin_is_its_first_failure_not_its_cliff(capsys):
    # LQR (payload 2) fails at 0.074 s (RMSE 3.80, over 2x the 0.50 at tau = 0), holds at
    # 0.075, is unstable at 0.079 and fails for good from 0.117: the margin is 0.073 s and
    # every failing delay is listed (checked here against single runs of sim).
    assert cli.main(["margin", "--controller", "lqr", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["margin"] == pytest.approx(0.073, abs=1e-12)
    assert out["failing"][:2] == [[0.074, 0.074], [0.079, 0.079]] and out["failing"][-1][1] == 0.5
    assert out["evaluations"] == 501
    from fo_quad_sim.study.sweep import RunSpec
    from fo_quad_sim.run.runner import simulate

    base = out["rmse_tau0"]
    for tau, fails in ((0.073, False), (0.074, True), (0.075, False), (0.079, True)):
        r = simulate(RunSpec("margin", "lqr", 0.5, 2.0, tau).scenario()).summary()
        assert (not r["stable"] or r["rmse"] > 2 * base) is fails, tau


def test_dask_matches_local():
    from distributed import Client, LocalCluster

    specs = grid_runs("D")[::3]   # one run of each law and cell mix, 4 runs
    over = {"duration": 1.0}
    local, _ = run_specs(specs, jobs=2, overrides=over)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        remote, _ = run_specs(specs, executor="dask", scheduler=client, overrides=over)
    assert set(local) == set(remote)
    for k in local:
        assert remote[k]["rmse"] == local[k]["rmse"] and remote[k]["u_rms"] == local[k]["u_rms"]


def test_roundoff_ensemble_specs_and_summary():
    from fo_quad_sim.study.sweep import ensemble_specs, ensemble_summary

    extra = ensemble_specs(3)
    assert len(extra) == 16 * 2 and len({s.key for s in extra}) == 32   # 4 laws x 4 cells x 2 offsets
    assert all("@" in s.key and s.scenario().initial_position[0] == s.offset > 0 for s in extra)
    res = {sp.key: {"rmse": 1.0} for sp in grid_runs("D")}
    res.update({sp.key: {"rmse": None if sp.controller == "lqr" else 1.0 + sp.offset * 1e9 / 10} for sp in extra})
    summ = ensemble_summary(res, 3)
    fopid = summ["D/fopid/0.5/2/0.05"]
    assert fopid["rmse"] == [1.0, 1.1, 1.2] and fopid["unstable"] == 0
    assert fopid["spread"] == pytest.approx(0.2)
    assert summ["D/lqr/0.5/2/0.05"]["unstable"] == 2 and summ["D/lqr/0.5/2/0.05"]["spread"] is None


def test_control_figures_of_grids_a_b_c(tmp_path):
    out = tmp_path / "rep"
    assert cli.main(["paper", "--grids", "A,B,C", "--duration", "1", "--out", str(out), "--no-margins",
                     "--json"]) == 0
    files = {p.name for p in out.iterdir()}
    for stem in ("fig3_grid_a_tracks", "fig4_grid_a_controls", "fig5_grid_b_tracks",
                 "fig6_grid_b_controls", "fig7_grid_c_tracks", "fig8_grid_c_controls"):
        for f in (f"{stem}.png", f"{stem}_stable.png"):    # our variant and stable, each
            assert f in files and (out / f).stat().st_size > 10_000, f
    assert {f"table{n}.csv" for n in range(3, 18)} <= files
    text = (out / "report.md").read_text()
    assert all(f"## Table {n}:" in text for n in range(3, 18))


def test_scan_margin_finds_the_first_failure_where_bisection_skips_it():
    # Fails on [0.074, 0.080], recovers, fails again from 0.2: the batched bisection's probes
    # (about 22 ms apart) step over the first window and report 0.199; the scan stops at the
    # first and lists both.
    from fo_quad_sim.study.margins import scan_margin

    def ok(t):
        return not (0.074 - 1e-12 <= t <= 0.080 + 1e-12 or t >= 0.2 - 1e-12)

    def ok_many(taus):
        return [ok(t) for t in taus]

    assert delay_margin(ok_many, resolution=1e-3, hi=0.5, probes=22) == pytest.approx(0.199, abs=1e-12)
    m, failing = scan_margin(ok_many, resolution=1e-3, hi=0.5, scan=5e-3, probes=22)
    assert m == pytest.approx(0.073, abs=1e-12)
    assert failing == [(0.075, 0.08), (0.2, 0.5)]
    assert scan_margin(lambda taus: [True] * len(taus), hi=0.3) == (0.3, [])
    assert scan_margin(lambda taus: [False] * len(taus))[0] is None


@pytest.mark.parametrize("scan", [1e-3, 5e-3])
def test_how_the_scan_is_grouped_never_changes_the_margin(scan):
    # The scan hands ok_many its points `batch` at a time (a margin flies the whole 1 ms scan
    # as batches of at most MAX_BATCH_RUNS runs); every point is judged alone, so the margin
    # and the failing windows are the same for every grouping, and the bisection after a
    # coarse scan still goes `probes` at a time.
    from fo_quad_sim.study.margins import scan_margin

    def ok(t):
        return not (0.074 - 1e-12 <= t <= 0.080 + 1e-12 or 0.13 - 1e-12 <= t <= 0.131 + 1e-12 or t >= 0.2 - 1e-12)

    answers = set()
    for batch in (None, 1, 7, 100, 501):
        asked = []

        def ok_many(taus, asked=asked):
            asked.append(len(taus))
            return [ok(t) for t in taus]

        m, failing = scan_margin(ok_many, resolution=1e-3, hi=0.5, scan=scan, probes=22, batch=batch)
        answers.add((m, tuple(failing)))
        n_scan = int(round(0.5 / scan)) + 1
        step = batch or 22
        scan_calls = -(-n_scan // step)
        assert asked[:scan_calls] == [step] * (scan_calls - 1) + [n_scan - step * (scan_calls - 1)]
        assert all(n <= 22 for n in asked[scan_calls:])
    assert len(answers) == 1
    m, failing = answers.pop()
    assert m == pytest.approx(0.073, abs=1e-12)
    assert failing[0][0] == pytest.approx(0.074 if scan == 1e-3 else 0.075) and failing[-1][1] == 0.5


def test_a_margin_flies_its_scan_in_batches_of_at_most_max_batch_runs(monkeypatch):
    # 500 delays after tau = 0: five batches of 100, not 23 of 22, each logged as it ends.
    from fo_quad_sim.run import batch as batch_module
    from fo_quad_sim.study import margins
    from fo_quad_sim.study.sweep import MAX_BATCH_RUNS

    sizes = []

    class Log:
        def __init__(self, tau):
            self.tau = tau

        def summary(self):
            return {"stable": self.tau < 0.3, "rmse": 0.5 + self.tau}

    def fake(scs, **kw):
        sizes.append(len(scs))
        return [Log(sc.tau) for sc in scs]

    monkeypatch.setattr(batch_module, "simulate_many", fake)
    lines = []
    m, base, evals, failing = margins.controller_margin("lqr", log=lines.append)
    assert sizes == [1] + [MAX_BATCH_RUNS] * 5 and len(lines) == 501
    assert m == pytest.approx(0.299, abs=1e-12) and base == 0.5 and failing == [(0.3, 0.5)]
