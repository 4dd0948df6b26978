"""The README's recipes run as printed, and print what the README shows; its variable
table is the FMU's.

Each recipe is a fenced block after an HTML comment `<!-- recipe: NAME -->`, and its
output a ```text block after `<!-- output: NAME -->`. Every Python recipe runs (the
design study is a shell command of minutes, not run here) in the checkout's top folder,
with the FMU under test in place of `target/fmu/QzsIsolator.fmu`, and its printed lines
(the FMU's log lines aside) must be the README's.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from qzs import fmu as H

README = H.REPO_ROOT / "README.md"
RECIPES = ("drop", "shock", "coupling-force", "coupling-motion", "design-study", "robustness")
# The design study and the Monte Carlo are sweeps (their tool is tested by
# tests/test_design_tool.py and tests/test_batch_runner.py); here only their command
# lines are checked against the tool's options.
NOT_RUN = ("design-study", "robustness")
# fmpy prints the FMU's log messages as "[WARNING] ..." (or another status) lines.
LOG_LINE = re.compile(r"^\[(OK|WARNING|DISCARD|ERROR|FATAL|PENDING)\] ")


def blocks(kind):
    """{name: (language, text)} of the fenced blocks after `<!-- kind: name ... -->`."""
    pattern = re.compile(r"<!-- " + kind + r": ([\w-]+)[^>]*-->\s*```(\w+)\n(.*?)```", re.S)
    found = {}
    for name, language, text in pattern.findall(README.read_text()):
        assert name not in found, f"two {kind} blocks named {name}"
        found[name] = (language, text)
    return found


def test_the_readme_has_the_four_recipes_and_their_outputs():
    recipes, outputs = blocks("recipe"), blocks("output")
    assert tuple(recipes) == RECIPES
    for name, (language, _) in recipes.items():
        if name in NOT_RUN:
            assert language == "sh", name
        else:
            assert language == "python", name
            assert outputs[name][0] == "text" and outputs[name][1].strip(), name


@pytest.mark.parametrize("name", [r for r in RECIPES if r not in NOT_RUN])
def test_recipe_runs_and_prints_what_the_readme_shows(name):
    code = blocks("recipe")[name][1]
    expected = blocks("output")[name][1].strip().splitlines()
    code = code.replace("'target/fmu/QzsIsolator.fmu'", repr(str(H.fmu_path())))
    run = subprocess.run([sys.executable, "-c", code], cwd=H.REPO_ROOT, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, f"recipe {name} failed:\n{run.stdout}\n{run.stderr}"
    printed = [line for line in run.stdout.strip().splitlines() if not LOG_LINE.match(line)]
    assert printed == expected


@pytest.mark.parametrize("name, subcommand", [("design-study", "design"), ("robustness", "montecarlo")])
def test_the_sweep_recipes_use_the_tools_options(name, subcommand):
    command = blocks("recipe")[name][1].strip()
    assert command.startswith(f".venv/bin/qzs {subcommand} "), command
    run = subprocess.run([sys.executable, "-m", "qzs", subcommand, "--help"],
                         cwd=H.REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    for option in re.findall(r"(--[\w-]+)", command):
        assert re.search(rf"\s{option}\b", run.stdout), f"{subcommand} --help has no {option}"


# ---------------------------------------------------------------- the variable table

def variable_table():
    """{name: (vr, causality, type, units)} from the README's table of variables."""
    text = README.read_text()
    start = text.index("| name | vr | causality | unit | start | meaning |")
    rows = {}
    for line in text[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        names = re.findall(r"`([^`]+)`", cells[0])
        vrs = []
        for part in cells[1].split(","):
            lo, _, hi = part.strip().partition("-")
            vrs += list(range(int(lo), int(hi or lo) + 1))
        units = [u.strip() for u in cells[3].split(",")] if cells[3] else [""]
        if len(units) == 1:
            units = units * len(names)
        assert len(names) == len(vrs) == len(units), line
        causality, _, kind = cells[2].partition(" (")
        kind = kind.split(",")[0].rstrip(")") or "Real"
        for n, vr, unit in zip(names, vrs, units):
            rows[n] = (vr, causality, kind, unit.split(" ")[0])
    return rows


def test_the_variable_table_is_the_fmus():
    """Every name, value reference, causality, type and unit in the README's table is
    the model description's, and every variable of the FMU (but the Model Exchange
    derivatives) is in the table."""
    table = variable_table()
    md = {v.name: v for v in H.model_description().modelVariables}
    for name, (vr, causality, kind, unit) in table.items():
        assert name in md, f"{name} is not in the FMU"
        v = md[name]
        unit_md = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        assert (vr, causality, kind, unit) == (v.valueReference, v.causality, v.type,
                                               unit_md or ""), name
    listed = set(table)
    absent = [n for n in md if not n.startswith("der(") and n not in listed]
    assert not absent, f"the README's table lacks {absent}"


# ---------------------------------------------------------------- links

def anchor(heading):
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces
    to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


@pytest.mark.parametrize("page", ["README.md"] + sorted(
    str(p.relative_to(H.REPO_ROOT)) for p in (H.REPO_ROOT / "docs").glob("*.md")))
def test_links_resolve_inside_the_repository(page):
    """Every relative link of the README and docs/ names a file of the checkout (and a
    heading of it, with #anchor); none leaves the repository."""
    path = H.REPO_ROOT / page
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)  # code spans, such as `input[name](t_k)`, hold no links
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    assert page != "README.md" or links, "the README links its docs"
    for link in links:
        if re.match(r"[a-z]+://", link):
            continue
        target, _, fragment = link.partition("#")
        file = (path.parent / target).resolve() if target else path
        assert file.is_relative_to(H.REPO_ROOT), f"{page}: {link} points outside the repository"
        assert file.exists(), f"{page}: {link} does not exist"
        if fragment:
            body = re.sub(r"```.*?```", "", file.read_text(), flags=re.S)
            headings = re.findall(r"^#+ (.+)$", body, flags=re.M)
            assert fragment in {anchor(h) for h in headings}, f"{page}: no heading #{fragment}"


# ---------------------------------------------------------------- every qzs command line

def qzs_command_lines():
    """Every `qzs ...` (or `.venv/bin/qzs ...`) command in the README's shell blocks,
    continuation lines joined, comments dropped."""
    import shlex

    commands = []
    for block in re.findall(r"```sh\n(.*?)```", README.read_text(), re.S):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] in ("qzs", ".venv/bin/qzs"):
                commands.append(words[1:])
    return commands


def test_every_qzs_command_in_the_readme_parses():
    """Each command line the README shows is one the `qzs` parser takes (its options
    and values), so that a reader who copies it gets a run, not a usage error."""
    from qzs import cli

    commands = qzs_command_lines()
    assert any(c[:2] == ["vibration", "transmissibility"] for c in commands)
    assert any(c[:2] == ["vibration", "random"] for c in commands)
    for argv in commands:
        try:
            cli.build_parser().parse_args(argv)
        except SystemExit as e:
            pytest.fail(f"the README's `qzs {' '.join(argv)}` does not parse (exit {e.code})")
