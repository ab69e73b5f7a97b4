"""``fo-quad variants``: the tables of RBF-ADFOBC variants (docs/rbf_adfobc_reproduction.md)."""

import math
from pathlib import Path

import pytest

from fo_quad_sim.cli import VARIANT_TABLES
from fo_quad_sim.run.runner import simulate
from fo_quad_sim.study.variants import TABLES, Table, markdown, run_table, table_scenarios


def test_the_parser_offers_every_table():
    assert tuple(sorted(TABLES)) == VARIANT_TABLES


@pytest.mark.parametrize("name", sorted(TABLES))
def test_every_cell_of_every_table_is_a_valid_scenario(name):
    t = TABLES[name]
    grid = table_scenarios(t)
    assert len(grid) == len(t.rows) and all(len(r) == len(t.columns) for r in grid)
    for row in grid:
        for cell in row:
            assert len(cell) == max(1, len(t.over))
            assert len({sc.to_dict()["controller"] for sc in cell}) == 1


def test_the_deviations_added_one_at_a_time_are_the_stable_variant():
    # The attempts table names the stable variant's deviations; added to the literal law they
    # must fly exactly as variant: stable does.
    t = TABLES["attempts"]
    labels = [label for label, _ in t.rows]
    v7, stable = labels.index("V7 +tilt limit 1.0 rad"), labels.index("stable (the variant)")
    grid = table_scenarios(t, duration=0.5)
    for a, b in zip(grid[v7], grid[stable]):
        la, lb = simulate(a[0]), simulate(b[0])
        assert (la.x == lb.x).all() and (la.u == lb.u).all()
    # and the literal law (V0) is not that
    lit, stab = simulate(grid[0][0][0]), simulate(grid[stable][0][0])
    assert not lit.stable and stab.stable


def test_a_cell_is_the_runs_it_names_and_changes_are_against_the_first_row():
    t = Table("small", {"controller": "rbf_adfobc", "tau": 0.05},
              [("defaults", {}), ("no learning", {"gains": {"learn_pos": 0.0, "learn_att": 0.0}})],
              [("β = 0.5", {"beta": 0.5})], over=({"payload": 2.0}, {"payload": 4.0}), cell="relative")
    res = run_table(t, duration=1.0, jobs=1)
    grid = table_scenarios(t, duration=1.0)
    for row, got in zip(grid, res["rows"]):
        want = sum(simulate(sc).metrics()["rmse"] for sc in row[0]) / 2
        assert got["cells"][0]["rmse"] == pytest.approx(want, rel=1e-12)
    first, second = res["rows"][0]["cells"][0], res["rows"][1]["cells"][0]
    assert "change" not in first
    assert second["change"] == pytest.approx(100 * (second["rmse"] / first["rmse"] - 1), rel=1e-12)
    text = markdown(res, t.cell)
    assert f"{second['rmse']:.4f} ({second['change']:+.1f} %)" in text


def test_a_diverged_run_shows_when_it_diverged():
    t = TABLES["attempts"]
    res = run_table(Table(t.title, t.base, t.rows[:1], t.columns[:1], cell=t.cell), duration=0.2, jobs=1)
    cell = res["rows"][0]["cells"][0]
    sc = table_scenarios(t, duration=0.2)[0][0][0]
    log = simulate(sc)
    assert not log.stable and cell["rmse"] is None
    assert math.isclose(cell["diverged_at"], len(log.t) * sc.dt, rel_tol=1e-9)
    assert f"diverged at {cell['diverged_at']:g} s" in markdown(res, t.cell)


DOC = Path(__file__).resolve().parents[1] / "docs" / "rbf_adfobc_reproduction.md"


def test_the_reproduction_report_names_every_table_and_shows_todays_numbers():
    text = DOC.read_text()
    for name in TABLES:
        assert f"`fo-quad variants {name}`" in text, name
    # one cell of each of two tables, flown again: the committed text is what the code gives
    for name, row, col in (("torque_delay", 0, 0), ("mismatch", 1, 0)):
        t = TABLES[name]
        res = run_table(Table(t.title, t.base, t.rows[row:row + 1], t.columns[col:col + 1], t.over, t.cell),
                        jobs=1)
        cell = res["rows"][0]["cells"][0]
        line = next(ln for ln in text.splitlines() if ln.startswith(f"| {t.rows[row][0]} |"))
        assert line.split(" | ")[col + 1] == f"{cell['rmse']:.4f}", (name, line)
