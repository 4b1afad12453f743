"""The documentation stays true to the repository.

- The committed notebooks are exactly what ``notebooks/_build.py`` writes (cells, cell ids, cell
  types and the notebook metadata), so a notebook edited by hand fails here: edit ``_build.py``
  and rerun it instead.
- Every ``docs/...`` path the package's docstrings cite exists, every relative link of the
  repository's Markdown files resolves, and the files below cite the shipped ``docs/`` pages
  rather than design notes that live outside the repository.
"""

from __future__ import annotations

import ast
import copy
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = REPO / "notebooks"
BUILD = NOTEBOOKS / "_build.py"


# ------------------------------------------------------------------------------ notebooks
def _source(cell: dict) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def _short(value: object, width: int = 160) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def notebook_differences(built: dict, committed: dict) -> list[str]:
    """What differs between two parsed notebooks in what ``_build.py`` writes ([] if nothing)."""
    out = []
    for key in ("nbformat", "nbformat_minor", "metadata"):
        if built.get(key) != committed.get(key):
            out.append(f"notebook {key}: built {_short(built.get(key))}, committed {_short(committed.get(key))}")
    cb, cc = built.get("cells", []), committed.get("cells", [])
    if len(cb) != len(cc):
        out.append(f"{len(cb)} cells built, {len(cc)} committed")
    for k, (b, c) in enumerate(zip(cb, cc)):
        for what, get in (
            ("cell_type", lambda x: x.get("cell_type")),
            ("id", lambda x: x.get("id")),
            ("source", _source),
            ("metadata", lambda x: x.get("metadata", {})),
        ):
            if get(b) != get(c):
                out.append(f"cell {k} {what}: built {_short(get(b))}, committed {_short(get(c))}")
    return out


@pytest.fixture(scope="module")
def built_notebooks(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    pytest.importorskip("nbformat", reason='building the notebooks needs the test extra: pip install ".[test]"')
    out = tmp_path_factory.mktemp("notebooks")
    before = {p.name: p.stat().st_mtime_ns for p in NOTEBOOKS.glob("*.ipynb")}
    proc = subprocess.run([sys.executable, str(BUILD), "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    built = {p.name: json.loads(p.read_text(encoding="utf-8")) for p in sorted(out.glob("*.ipynb"))}
    assert built, f"{BUILD.name} wrote no notebook into {out}"
    after = {p.name: p.stat().st_mtime_ns for p in NOTEBOOKS.glob("*.ipynb")}
    assert after == before, "_build.py --out DIR wrote into notebooks/"
    return built


def test_build_writes_every_committed_notebook(built_notebooks: dict[str, dict]):
    committed = sorted(p.name for p in NOTEBOOKS.glob("*.ipynb"))
    assert sorted(built_notebooks) == committed, "notebooks/ and _build.py's NOTEBOOKS list differ"


def test_committed_notebooks_are_the_build_output(built_notebooks: dict[str, dict]):
    problems = {}
    for name, built in built_notebooks.items():
        committed = json.loads((NOTEBOOKS / name).read_text(encoding="utf-8"))
        diff = notebook_differences(built, committed)
        if diff:
            problems[name] = diff[:5]
    assert not problems, (
        "committed notebooks differ from `python notebooks/_build.py` (edit _build.py and rerun it): "
        + json.dumps(problems, indent=1, ensure_ascii=False)[:4000]
    )


@pytest.mark.parametrize(
    "edit",
    ["source", "cell_type", "delete", "notebook_metadata", "cell_metadata"],
)
def test_a_hand_edit_is_detected(built_notebooks: dict[str, dict], edit: str):
    built = next(iter(built_notebooks.values()))
    edited = copy.deepcopy(built)
    cell = edited["cells"][0]
    if edit == "source":
        cell["source"] = _source(cell) + " "
    elif edit == "cell_type":
        cell["cell_type"] = "raw" if cell["cell_type"] != "raw" else "markdown"
    elif edit == "delete":
        del edited["cells"][-1]
    elif edit == "notebook_metadata":
        edited["metadata"]["kernelspec"]["name"] = "someone-elses-kernel"
    else:
        cell["metadata"] = {"tags": ["hand-edited"]}
    assert notebook_differences(built, edited)
    assert not notebook_differences(built, copy.deepcopy(built))


def test_sources_compare_as_text():
    lines = {"cell_type": "code", "id": "c00", "metadata": {}, "source": ["a\n", "b"]}
    text = dict(lines, source="a\nb")
    nb = {"nbformat": 4, "nbformat_minor": 5, "metadata": {}}
    assert not notebook_differences(dict(nb, cells=[lines]), dict(nb, cells=[text]))


# ------------------------------------------------------------------------------ citations
#: ``docs/...`` as a path of its own (not the tail of a longer one such as ``pydocs/x``).
DOCS_PATH = re.compile(r"(?<![\w./-])docs/[\w./-]*\w")


def _docstrings(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    nodes = [tree] + [n for n in ast.walk(tree) if isinstance(n, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))]
    return [d for n in nodes if (d := ast.get_docstring(n, clean=False))]


def test_docs_cited_in_the_package_docstrings_exist():
    cited: dict[str, set[str]] = {}
    for path in sorted((REPO / "underactuated").rglob("*.py")):
        for doc in _docstrings(path):
            for ref in DOCS_PATH.findall(doc):
                cited.setdefault(ref, set()).add(str(path.relative_to(REPO)))
    assert cited, "no docstring of the package cites docs/...: the docs citations (or this regex) are gone"
    missing = {ref: sorted(where) for ref, where in cited.items() if not (REPO / ref).exists()}
    assert not missing, f"docstrings cite files that are not in the repository: {missing}"


def test_the_shipped_docs_exist():
    for name in ("architecture.md", "errata.md", "results.md"):
        assert (REPO / "docs" / name).is_file(), f"docs/{name} is missing"
    assert "tests/errata.py" in (REPO / "docs" / "errata.md").read_text(encoding="utf-8")


MD_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"^#+\s+(.+?)\s*$", text, flags=re.M)}


MARKDOWN = ["README.md", "notebooks/README.md", "robots/README.md", "docs/*.md"]


def test_relative_links_in_markdown_resolve():
    broken = []
    files = sorted({p for pattern in MARKDOWN for p in REPO.glob(pattern)})
    assert REPO / "docs" / "architecture.md" in files
    for md in files:
        text = re.sub(r"```.*?```", "", md.read_text(encoding="utf-8"), flags=re.S)
        for target in MD_LINK.findall(text):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            file_part, _, anchor = target.partition("#")
            dest = (md.parent / file_part).resolve() if file_part else md
            if not dest.exists():
                broken.append(f"{md.relative_to(REPO)}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                broken.append(f"{md.relative_to(REPO)}: {target} (no such heading)")
    assert not broken, broken


#: Files that must cite docs/architecture.md and docs/errata.md, not the design notes kept
#: outside the repository, anywhere in the package, tests, notebooks and docs; this file is left
#: out because it spells the pattern.
CHECKED = [
    "underactuated/*.py",
    "underactuated/*/*.py",
    "tests/*.py",
    "notebooks/_build.py",
    "notebooks/*.ipynb",
    "notebooks/README.md",
    "README.md",
    "robots/README.md",
    "docs/*.md",
]
NOT_CHECKED = {"tests/test_docs.py"}
OUTSIDE_NOTES = re.compile(r"\b(?:DESIGN|ERRATA)\b|\.\./shared/")


def test_no_citation_of_notes_outside_the_repository():
    files = sorted({p for pattern in CHECKED for p in REPO.glob(pattern)})
    files = [p for p in files if str(p.relative_to(REPO)) not in NOT_CHECKED]
    assert REPO / "underactuated" / "controllers.py" in files and REPO / "tests" / "errata.py" in files
    hits = [
        f"{p.relative_to(REPO)}:{k}: {line.strip()}"
        for p in files
        for k, line in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1)
        if OUTSIDE_NOTES.search(line)
    ]
    assert not hits, "cite docs/architecture.md or docs/errata.md instead: " + "; ".join(hits)


def test_the_scenario_file_reference_has_every_key():
    """docs/scenario-files.md documents every key a scenario file takes, with its default."""
    import dataclasses

    from underactuated import Obstacle
    from underactuated.scenario import GA_KEYS, GASettings, ScenarioConfig
    from underactuated.space import SEARCH_KEYS

    text = (REPO / "docs" / "scenario-files.md").read_text(encoding="utf-8")
    internal = ("base_dir", "robot_file", "robot_urdf", "mesh_dirs", "robot_gravity", "ga", "search")  # loaders' own
    keys = [f.name for f in dataclasses.fields(ScenarioConfig) if f.name not in internal]
    keys += list(GA_KEYS) + list(SEARCH_KEYS) + [f.name for f in dataclasses.fields(Obstacle)]
    missing = [k for k in keys if f"`{k}`" not in text]
    assert not missing, f"docs/scenario-files.md lacks {missing}"
    for f in dataclasses.fields(GASettings):  # defaults as the code has them
        if f.default is not None:
            assert f"| `{f.name}` | `{f.default}` |" in text, f.name


def test_license_and_citation_ship():
    from underactuated._toml import tomllib

    assert "BSD 3-Clause License" in (REPO / "LICENSE").read_text(encoding="utf-8")
    meta = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert meta["license"] == "BSD-3-Clause"
    cff = (REPO / "CITATION.cff").read_text(encoding="utf-8")
    assert "Motion Planning and Trajectory Tracking of Underactuated Three-link Robots" in cff
    import underactuated

    assert meta["dynamic"] == ["version"]  # the one version string is underactuated.__version__
    assert f"version: {underactuated.__version__}" in cff


def test_the_module_map_names_every_module():
    """docs/architecture.md's module map has a row for every module of the package (a subpackage's
    files as `folder/file`), and its "What moved" table every alias kept for old import paths."""
    text = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("## Module map", 1)[1].split("\n## ", 1)[0]
    rows = {line.split("|")[1].strip() for line in section.splitlines() if line.startswith("| `")}
    named = {name.strip("` ") for row in rows for name in row.split(",")}
    package = REPO / "underactuated"
    missing = []
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package).with_suffix("").as_posix()
        if rel.startswith("kernel/") or rel == "__main__":  # the kernel's files are named in its row
            continue
        name = rel[: -len("/__init__")] + "/" if rel.endswith("/__init__") else rel
        if name not in named and rel not in named:
            missing.append(name)
    assert not missing, f"docs/architecture.md's module map lacks {missing}"


def test_install_hints_name_what_installs_here():
    """The distribution is not on the package index (issue 30): every hint gives the source-tree
    form of an extra that pyproject.toml has, and the [oc] hint's pins are that extra's."""
    from underactuated._toml import tomllib
    from underactuated.oc import INSTALL_HINT
    from underactuated.viz.plots import FFMPEG_HINT

    extras = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]["optional-dependencies"]
    assert 'python3 -m pip install ".[oc]" in a source checkout' in INSTALL_HINT
    assert "python3 -m pip install " + " ".join(extras["oc"]) in INSTALL_HINT  # or the pins themselves
    assert 'python3 -m pip install ".[movie]" in a source checkout' in FFMPEG_HINT
    assert any(dep.startswith("imageio-ffmpeg") for dep in extras["movie"])
    assert any(dep.startswith("pandas") for dep in extras["sweep"])
    assert extras["movie"][0] in extras["test"]  # the MP4 test runs wherever the tests do
    sources = [p.read_text(encoding="utf-8") for p in (REPO / "underactuated").rglob("*.py")]
    assert not [s for s in sources if re.search(r"pip install \S*underactuated-psc", s)]
