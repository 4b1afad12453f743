"""The robot resolver in every install mode: wheel, editable/source tree, CMake; the environment
variable; and the error that lists every place looked at. Each mode runs in a fresh interpreter
with a temporary working directory, so nothing leaks in from the checkout."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

import underactuated.robots as robots
from underactuated import ArmSpec, ResourceNotFound, UnknownName, generate_urdf
from underactuated._resources import ENV_VAR, robot_dirs, robots_dir

REPO = Path(__file__).resolve().parents[1]
SHIPPED = sorted(p.stem for p in (REPO / "robots").glob("*.urdf"))
SITE = sysconfig.get_path("purelib", vars={"base": "", "platbase": ""}).lstrip("/")  # lib/pythonX.Y/site-packages

PROBE = textwrap.dedent(
    """
    import json, sys
    import underactuated, underactuated.robots as robots
    from underactuated._resources import robots_dir
    arm = robots.load("paper-3r")
    print(json.dumps({"package": underactuated.__file__, "robots_dir": str(robots_dir()),
                      "names": robots.names(), "n": arm.n, "passive": list(arm.passive)}))
    """
)


def clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in (ENV_VAR, "PYTHONPATH", "PYTHONHOME")}
    env.update(extra)
    return env


def probe(cwd: Path, pythonpath: Path | None = None, script: str = PROBE, **env: str) -> dict:
    extra = {"PYTHONPATH": str(pythonpath)} if pythonpath is not None else {}
    proc = subprocess.run(
        [sys.executable, "-c", script],
        cwd=cwd,
        env=clean_env(**extra, **env),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run(*cmd: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=clean_env(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, (cmd, proc.stdout[-2000:], proc.stderr[-3000:])
    return proc


def resolved(path: str | Path) -> Path:
    return Path(path).resolve()


# ---------------------------------------------------------------- wheel
@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    run(
        sys.executable,
        "-m",
        "pip",
        "wheel",
        "-q",
        "--no-deps",
        "--no-index",
        "--no-build-isolation",
        "-w",
        out,
        REPO,
    )
    wheels = list(out.glob("underactuated_psc-*.whl"))  # the distribution underactuated-psc
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_wheel_is_pure_python_with_robots_inside(wheel):
    assert wheel.name.endswith("-py3-none-any.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        urdfs = sorted(n for n in names if n.startswith("underactuated/_robots/") and n.endswith(".urdf"))
        assert urdfs == sorted(f"underactuated/_robots/{name}.urdf" for name in SHIPPED)
        for name in SHIPPED:
            for ext in ("urdf", "json"):
                assert (
                    zf.read(f"underactuated/_robots/{name}.{ext}") == (REPO / "robots" / f"{name}.{ext}").read_bytes()
                )
        assert not any(n.endswith((".so", ".pyd", ".dll")) for n in names)
        assert not any(n.startswith("robots/") for n in names)  # inside the package, not top level
        assert not any(n.startswith("underactuated/bench/") for n in names)  # the benchmark is the checkout's
        assert "underactuated/oc/solve.py" in names and "underactuated/search/optimize.py" in names
        entry_points = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
        assert "underactuated = underactuated.cli:main" in zf.read(entry_points).decode()
        metadata_file = next(n for n in names if n.endswith(".dist-info/METADATA"))
        requires = [line for line in zf.read(metadata_file).decode().splitlines() if line.startswith("Requires-Dist")]
        assert any(line.startswith("Requires-Dist: pin") for line in requires)
        assert not any(line.startswith("Requires-Dist: pinocchio") for line in requires)


def test_wheel_install_resolves_package_data(wheel, tmp_path):
    target = tmp_path / "target"
    run(sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--target", target, wheel)
    work = tmp_path / "work"
    work.mkdir()
    out = probe(work, pythonpath=target)
    assert resolved(out["package"]).is_relative_to(target.resolve())
    assert resolved(out["robots_dir"]) == (target / "underactuated" / "_robots").resolve()
    assert out["names"] == SHIPPED
    assert (out["n"], out["passive"]) == (3, [2])
    env = {**os.environ, "PYTHONPATH": str(target)}
    bench = subprocess.run(
        [sys.executable, "-m", "underactuated", "bench", "--quick"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bench.returncode == 2 and "measures a source checkout" in bench.stderr, bench.stderr


# ---------------------------------------------------------------- editable / source tree
def test_source_tree_resolves_repo_robots(tmp_path):
    out = probe(tmp_path, pythonpath=REPO)
    assert resolved(out["package"]) == (REPO / "underactuated" / "__init__.py").resolve()
    assert resolved(out["robots_dir"]) == (REPO / "robots").resolve()
    assert out["names"] == SHIPPED


def test_installed_distribution_resolves_for_its_kind(tmp_path):
    """The environment's own install of the package: editable -> <repo>/robots, wheel -> package data."""
    try:
        dist = metadata.distribution("underactuated-psc")
    except metadata.PackageNotFoundError:
        pytest.skip("underactuated is not installed in this environment (only on sys.path)")
    direct = json.loads(dist.read_text("direct_url.json") or "{}")
    editable = direct.get("dir_info", {}).get("editable", False)
    out = probe(tmp_path)
    package = resolved(out["package"]).parent
    if editable:
        source = Path(direct["url"].removeprefix("file://")).resolve()
        assert package == source / "underactuated"
        assert resolved(out["robots_dir"]) == source / "robots"
    else:
        assert resolved(out["robots_dir"]) == package / "_robots"
    assert out["names"] == SHIPPED


# ---------------------------------------------------------------- CMake
@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not on PATH")
def test_cmake_install_resolves_share_robots(tmp_path):
    build, prefix = tmp_path / "build", tmp_path / "prefix"
    run("cmake", "-S", REPO, "-B", build, f"-DPython3_EXECUTABLE={sys.executable}")
    run("cmake", "--install", build, "--prefix", prefix)
    share = prefix / "share" / "underactuated" / "robots"
    assert sorted(p.stem for p in share.glob("*.urdf")) == SHIPPED
    for name in SHIPPED:
        assert (share / f"{name}.urdf").read_bytes() == (REPO / "robots" / f"{name}.urdf").read_bytes()
        assert (share / f"{name}.json").is_file()
    site = prefix / SITE
    assert (site / "underactuated" / "__init__.py").is_file()
    assert not list(site.rglob("__pycache__"))
    work = tmp_path / "work"
    work.mkdir()
    out = probe(work, pythonpath=site)
    assert resolved(out["package"]).is_relative_to(prefix.resolve())
    assert resolved(out["robots_dir"]) == share.resolve()
    assert out["names"] == SHIPPED
    # ctest knows the test suite
    listing = run("ctest", "--test-dir", build, "-N").stdout if shutil.which("ctest") else "pytest"
    assert "pytest" in listing


# ---------------------------------------------------------------- environment variable, errors
def test_environment_variable_wins(tmp_path, monkeypatch):
    generate_urdf(ArmSpec.uniform(2, passive=[0], name="custom"), tmp_path / "custom.urdf")
    monkeypatch.setenv(ENV_VAR, str(tmp_path))
    assert robot_dirs()[0] == tmp_path
    assert robots_dir() == tmp_path
    assert robots.names() == ["custom"]
    assert robots.load("custom").n == 2
    with pytest.raises(UnknownName, match="unknown robot 'paper-3r'; valid: custom"):
        robots.load("paper-3r")  # the shipped arms are not mixed in
    monkeypatch.delenv(ENV_VAR)
    assert robots_dir() != tmp_path and "paper-3r" in robots.names()


def test_environment_variable_in_a_fresh_interpreter(tmp_path):
    robots_folder = tmp_path / "mine"
    robots_folder.mkdir()
    shutil.copy(REPO / "robots" / "paper-3r.urdf", robots_folder)
    out = probe(tmp_path, pythonpath=REPO, **{ENV_VAR: str(robots_folder)})
    assert resolved(out["robots_dir"]) == robots_folder.resolve()
    assert out["names"] == ["paper-3r"]


def test_environment_variable_without_robots_falls_back_and_is_listed(tmp_path, monkeypatch):
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.setenv(ENV_VAR, str(empty))
    assert robot_dirs()[0] == empty
    assert robots_dir() != empty  # documented order: the next place that holds robots


def test_nothing_found_lists_every_place(tmp_path):
    """A package copy with no robots anywhere near it: the error names each place in order."""
    prefix = tmp_path / "prefix"
    site = prefix / SITE
    shutil.copytree(
        REPO / "underactuated",
        site / "underactuated",
        ignore=shutil.ignore_patterns("__pycache__", "_robots"),
    )
    empty = tmp_path / "empty"
    empty.mkdir()
    script = textwrap.dedent(
        """
        import json, sys
        from underactuated import ResourceNotFound, Arm
        from underactuated._resources import robots_dir
        import underactuated.robots as robots
        out = {"prefix": sys.prefix}
        try:
            robots_dir()
        except ResourceNotFound as exc:
            out.update(places=exc.places, message=str(exc), file_error=isinstance(exc, FileNotFoundError))
        try:
            robots.load("paper-3r")
        except ResourceNotFound as exc:
            out["load"] = str(exc)
        try:
            Arm.from_urdf("paper-3r")
        except ValueError as exc:
            out["from_urdf"] = f"{type(exc).__name__}: {exc}"
        print(json.dumps(out))
        """
    )
    sys_share = Path(sys.prefix) / "share" / "underactuated" / "robots"
    if sys_share.is_dir():
        pytest.skip(f"{sys_share} exists in this environment")
    out = probe(tmp_path, pythonpath=site, script=script, **{ENV_VAR: str(empty)})
    package = (site / "underactuated").resolve()
    expected = [
        str(empty),
        str(package / "_robots"),
        str(package.parent / "robots"),
        str(prefix.resolve() / "share" / "underactuated" / "robots"),
        str(Path(out["prefix"]) / "share" / "underactuated" / "robots"),
    ]
    assert out["places"] == expected
    for place in expected:
        assert place in out["message"]
    assert ENV_VAR in out["message"]
    assert out["file_error"] is True
    assert out["load"] == out["message"]
    assert out["from_urdf"].startswith("URDFError") and "none found" in out["from_urdf"]


def test_resource_not_found_formats_places():
    exc = ResourceNotFound("thing", ["/a", "/b"])
    assert str(exc) == "thing not found. Looked in:\n  /a\n  /b"
    assert isinstance(exc, FileNotFoundError) and isinstance(exc, ValueError)


def test_the_package_needs_no_python_above_requires_python():
    """pyproject's requires-python (3.10: Ubuntu 22.04, ROS 2 Humble) holds for every module,
    checked statically by vermin, since no 3.10 interpreter is at hand (a 3.11-only module such
    as tomllib, imported unguarded, installs on 3.10 and fails at import)."""
    from underactuated._toml import tomllib

    low = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["requires-python"]
    assert low.startswith(">=")
    vermin = shutil.which("vermin") or str(Path(sys.executable).parent / "vermin")
    if not Path(vermin).is_file():
        pytest.fail('vermin is missing: pip install ".[test]" installs it')
    out = subprocess.run(
        [vermin, f"-t={low[2:]}-", "--no-tips", "--violations", "--eval-annotations", str(REPO / "underactuated")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_one_version_string():
    """The version is written once (``underactuated.__version__``): the built distribution and the
    citation file say the same."""
    import underactuated

    text = (REPO / "pyproject.toml").read_text()
    assert 'dynamic = ["version"]' in text and 'path = "underactuated/__init__.py"' in text
    cff = (REPO / "CITATION.cff").read_text()
    assert f"\nversion: {underactuated.__version__}\n" in cff
