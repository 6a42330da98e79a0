"""README.md and the pages of docs/ against the code and the result files: every ``gearcore``
command and ``--flag`` they write exists, every repository path they cite exists, and the counts
they quote are the ones computed here."""
from __future__ import annotations

import argparse
import csv
import glob
import json
import re
import statistics
from pathlib import Path

import pytest

from gearcore import _core
from gearcore.cli import build_parser
from gearcore.diagnosis.effects import CATALOGUE
from gearcore.study import default_readings

REPO = Path(__file__).resolve().parents[2]
TOP_DIRS = ("cpp", "bindings", "python", "tests", "bench", "docs", "examples", ".ci")
TOP_FILES = ("Makefile", "pyproject.toml", "CMakeLists.txt", "README.md", ".gitignore")
# flags of other tools that the docs name (Sphinx, pytest, pip, make)
# pages the site build generates (the gallery, the API stubs): their links are checked by `make docs`
GENERATED = ("auto_examples/", "api/generated/")
OTHER_TOOLS_FLAGS = {"--keep-going", "--no-build-isolation", "--output-on-failure", "--tool", "--toggle-collect"}


def _pages() -> list[Path]:
    readme = REPO / "README.md"
    if not readme.is_file() or not (REPO / "docs").is_dir():
        pytest.skip("README.md and docs/ are not in this checkout (an installed-package test run)")
    return [readme, *sorted((REPO / "docs").rglob("*.md"))]


def _code(text: str) -> list[str]:
    """The lines of fenced code blocks and the inline code spans of a Markdown text."""
    out = []
    for block in re.findall(r"^(`{3,}|~{3,})[^\n]*\n(.*?)^\1", text, flags=re.M | re.S):
        out += block[1].splitlines()
    prose = re.sub(r"^(`{3,}|~{3,})[^\n]*\n.*?^\1", "", text, flags=re.M | re.S)
    out += [a or b for a, b in re.findall(r"``(.+?)``|`([^`\n]+)`", prose)]
    return out


def _joined(lines: list[str]) -> list[str]:
    """Shell lines with their backslash continuations joined."""
    out, current = [], ""
    for line in lines:
        if line.rstrip().endswith("\\"):
            current += line.rstrip()[:-1] + " "
        else:
            out.append(current + line)
            current = ""
    return out + ([current] if current else [])


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(actions[0].choices)


def _flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


def _command_uses(pages: list[Path]):
    """(page, command, flags on that command line) for every ``gearcore CMD …`` in code."""
    for page in pages:
        for line in _joined(_code(page.read_text(encoding="utf-8"))):
            if re.search(r"\b(from|import)\s+gearcore\b", line):
                continue
            for m in re.finditer(r"(?<![\w./-])gearcore[ \t]+([a-z][\w-]*)", line):
                rest = line[m.end():]
                rest = re.split(r"\s(?:&&|\||;)\s|(?<![\w-])gearcore[ \t]", rest)[0]
                yield page, m.group(1), re.findall(r"(?<![\w-])(--[a-z][\w-]*)", rest)


def test_every_command_and_flag_named_exists():
    pages = _pages()
    commands = _subcommands()
    main_flags = _flags(build_parser())
    bad = []
    for page, command, flags in _command_uses(pages):
        where = page.relative_to(REPO)
        if command not in commands:
            bad.append(f"{where}: gearcore {command}")
            continue
        bad += [f"{where}: gearcore {command} {f}" for f in flags if f not in _flags(commands[command]) | main_flags]
    assert not bad, f"commands or flags that the CLI does not have: {bad}"


def _known_flags() -> set[str]:
    known = set(OTHER_TOOLS_FLAGS) | _flags(build_parser())
    for parser in _subcommands().values():
        known |= _flags(parser)
    for script in (REPO / "bench").glob("*.py"):
        known |= set(re.findall(r"add_argument\(\s*\"(--[\w-]+)\"", script.read_text(encoding="utf-8")))
    for source in [REPO / "bench" / "gearcore_bench.cpp", REPO / "bench" / "run_bench.py"]:
        if source.is_file():
            known |= set(re.findall(r"\"(--[a-z][\w-]*)", source.read_text(encoding="utf-8")))
    return known


def test_every_flag_named_alone_exists_somewhere():
    """A flag written on its own (`--forms`, `--counts-per-rev PINION GEAR`) is an option of a
    gearcore command, of a bench script or of gearcore_bench."""
    known = _known_flags()
    bad = []
    for page in _pages():
        for span in _code(page.read_text(encoding="utf-8")):
            for flag in re.findall(r"(?:^|\s|\[)(--[a-z][\w-]*)", span):
                if flag not in known:
                    bad.append(f"{page.relative_to(REPO)}: {flag}")
    assert not bad, f"flags that no gearcore command, bench script or gearcore_bench has: {sorted(set(bad))}"


_PATH = re.compile(r"(?<![\w./-])((?:" + "|".join(re.escape(d) for d in TOP_DIRS) + r")/[\w./*{},-]*[\w/*}])")
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _exists(base: Path, text: str) -> bool:
    """``text``, a path relative to ``base``, exists; with ``*`` or ``{a,b}`` every alternative matches a file."""
    patterns = [text]
    brace = re.search(r"\{([^}]*)\}", text)
    if brace:
        patterns = [text[:brace.start()] + alt + text[brace.end():] for alt in brace.group(1).split(",")]
    return all(glob.glob(str(base / p)) for p in patterns)


def test_every_cited_path_exists():
    bad = []
    for page in _pages():
        text = page.read_text(encoding="utf-8")
        for m in _PATH.finditer(text):
            cited = m.group(1).rstrip(".,")
            if not _exists(REPO, cited):
                bad.append(f"{page.relative_to(REPO)}: {cited}")
        for target in _LINK.findall(text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            local = target.split("#")[0]
            if local and not local.startswith(GENERATED) and not (page.parent / local).exists():
                bad.append(f"{page.relative_to(REPO)}: link {target}")
    assert not bad, f"cited paths that do not exist: {bad}"


def _suite(name: str) -> dict[str, float]:
    rows = [json.loads(line) for line in (REPO / "bench" / name).read_text(encoding="utf-8").splitlines() if line]
    random_sets = [r for r in rows if r["kind"] != "hard"]
    return {"cases": len(rows), "right_set": sum(r["set_ok"] for r in rows), "every": sum(r["ok"] for r in rows),
            "median_per_point": round(statistics.median(r["simulations"] / r["points"] for r in random_sets), 1)}


def test_the_suite_figures_quoted_are_the_result_files():
    default, forms = _suite("diagnosis_results.jsonl"), _suite("diagnosis_results_forms.jsonl")
    quoted = []
    for page in _pages():
        text = " ".join(page.read_text(encoding="utf-8").split())
        for m in re.finditer(r"the right set of causes in (\d+)(?: of (\d+))?(?: cases)?, every criterion in (\d+)", text):
            quoted.append((page.name, "default", [int(g) for g in m.groups() if g]))
        for m in re.finditer(r"\(`--forms`\), (\d+) and (\d+)|the right set in (\d+) of (\d+), every criterion in (\d+)", text):
            quoted.append((page.name, "forms", [int(g) for g in m.groups() if g]))
        for m in re.finditer(r"median of ([\d.]+) simulations per point", text):
            assert float(m.group(1)) == default["median_per_point"], (page.name, m.group(0), default)
        for m in re.finditer(r"a median of\s+([\d.]+) s, at most ([\d.]+) s", text):
            summary = (REPO / "bench" / "diagnosis_results.md").read_text(encoding="utf-8")
            assert f"median {m.group(1)}, max {m.group(2)}." in summary, (page.name, m.group(0))
        for m in re.finditer(r"(\d+) of (\d+) null sets diagnosed `none`", text):
            null = (REPO / "bench" / "diagnosis_null_results.md").read_text(encoding="utf-8")
            found = [tuple(map(int, g)) for g in re.findall(r"Verdict `none`: (\d+) of (\d+)", null)]
            assert (int(m.group(1)), int(m.group(2))) == tuple(map(sum, zip(*found))), (page.name, m.group(0), found)
    assert quoted, "no suite figure found in README.md or docs/ (the patterns above no longer match)"
    for name, which, numbers in quoted:
        figures = default if which == "default" else forms
        expected = {"default": [[figures["right_set"], figures["cases"], figures["every"]],
                                [figures["right_set"], figures["every"]]],
                    "forms": [[figures["right_set"], figures["every"]],
                              [figures["right_set"], figures["cases"], figures["every"]]]}[which]
        assert numbers in expected, f"{name}: {which} suite quoted as {numbers}, the rows say {figures}"


def _readings_csv() -> list[dict[str, str]]:
    with open(REPO / "docs" / "readings" / "readings.csv", encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def test_counts_quoted_are_computed():
    """Counts of options, effects, model keys, readings and statements that README.md or docs/
    quote are the code's; counts of tests are never typed (they change with every test)."""
    rows = _readings_csv()
    counts = {
        r"(\d+) (?:solver )?options": len(_core.simulation_option_names()),
        r"(\d+) (?:catalogue )?effects": len(CATALOGUE),
        r"(\d+) model[- ]file keys": len(_core.config_keys()),
        r"(\d+) readings": len({r["reading"] for r in rows}),
        r"(\d+) (?:of the paper's )?statements": len({r["statement_index"] for r in rows}),
    }
    assert counts[r"(\d+) readings"] == len(default_readings())
    bad = []
    for page in _pages():
        text = " ".join(page.read_text(encoding="utf-8").split())
        for pattern, value in counts.items():
            for m in re.finditer(r"(?<![\w.§-])" + pattern + r"\b", text):
                if int(m.group(1)) != value:
                    bad.append(f"{page.relative_to(REPO)}: '{m.group(0)}' (computed: {value})")
        for m in re.finditer(r"(?<![\w.-])\d+ (?:pytest |python |C\+\+ |GoogleTest )?(?:tests|passed)\b", text):
            bad.append(f"{page.relative_to(REPO)}: '{m.group(0)}' (a count of tests: say none)")
    assert not bad, f"counts that are typed, not computed: {bad}"


def test_the_checks_can_fail(tmp_path):
    """The extractors find what they look for."""
    lines = _joined(_code("```\n$ gearcore diagnose rig --json d.json \\\n    --nope\n```\nand `gearcore frc x`"))
    assert any("--nope" in line for line in lines)
    page = tmp_path / "p.md"
    page.write_text("```\ngearcore diagnose rig --json d.json --nope\nfrom gearcore import x\n```\n", encoding="utf-8")
    uses = list(_command_uses([page]))
    assert uses == [(page, "diagnose", ["--json", "--nope"])]
    assert "--nope" not in _flags(_subcommands()["diagnose"])
    assert not _exists(REPO, "bench/nothing_*.md") and not _exists(REPO, "bench/nothing.md")
    assert _exists(REPO, "bench/diagnosis_{suite,null}.py") and not _exists(REPO, "bench/diagnosis_{suite,nothing}.py")


def test_the_site_lists_pages_that_exist_and_every_page(tmp_path):
    """docs/conf.py completes the index's toctree: a page named but not written yet is left out, a
    page written but not named is added (so pages other parts of the project add appear)."""
    import runpy

    conf = REPO / "docs" / "conf.py"
    if not conf.is_file():
        pytest.skip("docs/conf.py is not in this checkout")
    complete = runpy.run_path(str(conf))["complete_toctree"]
    for name in ("model", "diagnosis", "folds-later"):
        (tmp_path / f"{name}.md").write_text(f"# {name}\n", encoding="utf-8")
    index = "# x\n\n```{toctree}\n:maxdepth: 2\n\nmodel\ndecision-rule\ndiagnosis\n```\n\ntext\n"
    out = complete(index, tmp_path)
    entries = out.split("```{toctree}")[1].split("```")[0].split()
    assert entries == [":maxdepth:", "2", "model", "diagnosis", "folds-later"]
    assert out.endswith("```\n\ntext\n")
