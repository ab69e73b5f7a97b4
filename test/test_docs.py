"""The docs against the code: the README's commands, every link of README and docs/, the
committed paper report against a fresh run of a few of its cells, and numpydoc sections on the
public Python API a user calls."""

import inspect
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
EXE = Path(sys.prefix) / "bin" / "fo-quad"


def _readme_commands():
    """Every command line of the README's ``sh`` blocks, its comment cut off."""
    text = README.read_text()
    lines = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            if line:
                lines.extend(part.strip() for part in line.split("&&"))
    return lines


def test_the_readme_fo_quad_commands_parse_with_todays_flags():
    from fo_quad_sim.cli import build_parser

    parser = build_parser()
    seen = []
    for line in _readme_commands():
        argv = shlex.split(line)
        if not argv[0].endswith("fo-quad"):
            continue
        seen.append(argv[1])
        try:
            parser.parse_args(argv[1:])
        except SystemExit:
            pytest.fail(f"the README's `{line}` does not parse")
    assert {"sim", "swap", "analyze", "paper", "montecarlo", "tune", "run"} <= set(seen), seen


def test_the_readme_names_only_what_exists():
    # ros2 run NODE: an executable ros2 run finds; ros2 launch: the launch file and its
    # arguments; files and folders given as arguments: in the repository.
    from fo_quad_msgs.contract import NODES

    launch_args = set(re.findall(r'^\s*\("(\w+)", ', (ROOT / "launch" / "sim.launch.py").read_text(), flags=re.M))
    ran = []
    for line in _readme_commands():
        argv = shlex.split(line)
        if argv[:2] == ["ros2", "run"]:
            assert argv[2] == "fo_quad" and (ROOT / "scripts" / argv[3]).is_file(), line
            ran.append(argv[3])
        elif argv[:2] == ["ros2", "launch"]:
            assert (ROOT / "launch" / argv[3]).is_file(), line
            given = {a.split(":=")[0] for a in argv[4:]}
            assert given <= launch_args, (line, given - launch_args)
        elif argv[:3] == ["ros2", "param", "set"]:
            assert argv[3].lstrip("/") in NODES, line
        for arg in argv[1:]:
            for word in shlex.split(arg) if " " in arg else [arg]:
                if re.match(r"^(examples|config|docs|launch)/", word):
                    assert (ROOT / word).exists(), f"{line}: {word} is not in the repository"
    assert set(ran) == set(NODES), ran


def test_the_readme_first_tour_command_prints_what_it_says():
    line = _readme_commands()[2]   # after `make run` and `make test`
    argv = shlex.split(line)
    assert argv[:2] == [".venv/bin/fo-quad", "sim"], line
    out = subprocess.run([str(EXE), *argv[1:], "--json"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["stable"] is True and res["rmse"] > 0 and len(res["u_rms"]) == 4


def _links(path: Path):
    text = path.read_text()
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return re.findall(r"\]\(([^)\s]+)\)", text)


def _anchors(md: Path):
    out = set()
    for head in re.findall(r"^#+\s+(.*)$", md.read_text(), flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", head.strip().lower()).replace(" ", "-")
        out.add(slug)
    return out


def test_every_link_of_the_readme_and_the_docs_points_into_the_repository():
    bad = []
    for doc in [README, *sorted((ROOT / "docs").rglob("*.md"))]:
        for link in _links(doc):
            if re.match(r"^[a-z]+://|^mailto:", link):
                continue
            target, _, anchor = link.partition("#")
            dest = (doc.parent / target).resolve() if target else doc
            if not dest.exists():
                bad.append(f"{doc.relative_to(ROOT)}: {link}")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                bad.append(f"{doc.relative_to(ROOT)}: {link} (no such heading)")
    assert not bad, bad


def _report_runs():
    return json.loads((ROOT / "docs" / "paper_report" / "results.json").read_text())["runs"]


def test_the_readme_results_table_is_the_committed_report():
    runs = _report_runs()
    rows = re.findall(r"^\| (\d), (0\.\d+) \| ([\d.]+) \| [\d.]+ \| ([\d.]+) \| [\d.]+ \| \*\*([\d.]+)\*\* \|",
                      README.read_text(), flags=re.M)
    assert len(rows) == 4, rows
    for payload, tau, lqr, fopid, ours in rows:
        cell = f"0.5/{payload}/{float(tau):g}"
        for label, shown in (("lqr", lqr), ("fopid", fopid), ("rbf_adfobc", ours)):
            assert f"{runs[f'D/{label}/{cell}']['rmse']:.4f}" == shown, (label, cell)


@pytest.mark.parametrize("key", ["D/lqr/0.5/2/0.05", "D/fopid/0.5/4/0.1", "D/rbf_adfobc/0.5/2/0.05"])
def test_the_committed_paper_report_is_what_the_code_gives_today(key):
    # A few Table 19 cells of docs/paper_report flown again: the same RMSE and control RMS to
    # the last digit, or the report (and the README's table from it) has drifted from the code.
    from fo_quad_sim.run.runner import simulate
    from fo_quad_sim.study.sweep import grid_runs

    spec = next(s for s in grid_runs("D") if s.key == key)
    got = simulate(spec.scenario()).summary()
    want = _report_runs()[key]
    assert (got["rmse"], got["u_rms"]) == (want["rmse"], want["u_rms"])


#: The public Python API a user calls: module -> names whose docstrings carry numpydoc sections.
PUBLIC_API = {
    "fo_quad_sim.run.runner": ("simulate", "build_controllers", "control_rows"),
    "fo_quad_sim.run.batch": ("simulate_batch", "simulate_many"),
    "fo_quad_sim.study.sweep": ("grid_runs", "run_scenarios", "run_specs", "ensemble_specs"),
    "fo_quad_sim.study.margins": ("delay_margin", "scan_margin", "controller_margin"),
    "fo_quad_sim.study.montecarlo": ("scenarios", "summarize", "run_montecarlo"),
    "fo_quad_sim.study.montecarlo_config": ("MonteCarloConfig",),
    "fo_quad_sim.study.montecarlo_report": ("write_report",),
    "fo_quad_sim.study.tune": ("tune", "gains_file"),
    "fo_quad_sim.study.tune_config": ("TuneConfig",),
    "fo_quad_sim.study.optimizers": ("pso", "de"),
    "fo_quad_sim.model.scenario": ("Scenario",),
    "fo_quad_control.laws.lqr": ("LQRConfig",),
    "fo_quad_control.laws.fopid": ("FOPIDConfig",),
    "fo_quad_control.laws.rbf_adfobc.config": ("RBFADFOBCConfig",),
}


def _section(doc: str, title: str) -> str:
    m = re.search(rf"^\s*{title}\n\s*-{{{len(title)}}}\n(.*?)(?=^\s*\w[\w ]*\n\s*-{{3,}}\n|\Z)", doc, flags=re.S | re.M)
    return m.group(1) if m else ""


def _documented(section: str):
    """The names a numpydoc section documents: its unindented lines, ``a, b : type``."""
    names = set()
    for line in section.splitlines():
        m = re.match(r"^(\w[\w, ]*?)\s*(:.*)?$", line)
        if m:
            names.update(n.strip() for n in m.group(1).split(","))
    return names


@pytest.mark.parametrize("module,name", [(m, n) for m, names in PUBLIC_API.items() for n in names])
def test_the_public_api_has_numpydoc_sections(module, name):
    import dataclasses
    import importlib

    obj = getattr(importlib.import_module(module), name)
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj):
        assert dataclasses.is_dataclass(obj), name
        wanted = {f.name for f in dataclasses.fields(obj) if not f.name.startswith("_")}
        have = _documented(_section(doc, "Attributes"))
    else:
        wanted = {p for p in inspect.signature(obj).parameters}
        have = _documented(_section(doc, "Parameters"))
        assert _section(doc, "Returns").strip(), f"{module}.{name}: no Returns section"
    assert wanted <= have, f"{module}.{name}: not documented: {sorted(wanted - have)}"


def test_the_numpydoc_check_finds_an_undocumented_parameter():
    def f(a, b):
        """Do.

        Parameters
        ----------
        a : int
            The a.

        Returns
        -------
        int
        """

    doc = inspect.getdoc(f)
    assert _documented(_section(doc, "Parameters")) == {"a"}
    assert _section(doc, "Returns").strip() == "int"
