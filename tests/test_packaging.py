"""exopin installs anywhere: the built wheel carries its data, and the core needs no study extra.

The wheel is built without network (``python -m build --no-isolation``, from a copy of the
sources, so that the checkout gets no ``build/`` folder) and checked: its files (every module,
URDF, configuration and gait file; the licence; nothing else), its metadata (the core
requirements, the extras, the console script) and, unpacked into a folder outside the checkout,
that it finds its data from any working directory and writes nothing inside the package.
"""

from __future__ import annotations

import email.parser
import json
import os
import shutil
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from pathlib import Path

import pytest

from exopin.errors import ExopinError, MissingExtra

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
VERSION = PYPROJECT["project"]["version"]
STUDY_ONLY = ("optuna", "dask", "distributed")
EXTRA_HINT = "needs the studies extra: pip install 'exopin[studies]'"


def _name(requirement: str) -> str:
    """The distribution name of a requirement string (``"dask[distributed]>=2024.1"`` -> dask)."""
    for stop in "[<>=!~;( ":
        requirement = requirement.split(stop)[0]
    return requirement.strip().lower()


def _source_files(folder: Path) -> list[Path]:
    """The files under ``folder`` that a wheel must carry (no byte code, no build leftovers)."""
    return sorted(
        p
        for p in folder.rglob("*")
        if p.is_file()
        and "__pycache__" not in p.parts
        and not any(part.endswith(".egg-info") for part in p.parts)
        and p.suffix != ".pyc"
    )


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    """The wheel and the sdist built from a copy of the repository's sources."""
    project = tmp_path_factory.mktemp("project")
    for name in (
        "pyproject.toml",
        "README.md",
        "LICENSE",
        "MANIFEST.in",
        "CHANGELOG.md",
        "CITATION.cff",
    ):
        if (ROOT / name).exists():
            shutil.copy2(ROOT / name, project / name)
    for name in ("src", "urdf", "configs"):
        shutil.copytree(
            ROOT / name,
            project / name,
            ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc"),
        )
    out = tmp_path_factory.mktemp("dist")
    done = subprocess.run(
        [sys.executable, "-m", "build", "--sdist", "--wheel", "--no-isolation", "--outdir", out],
        cwd=project,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, (
        "the wheel does not build (pip install -e '.[test]' brings build and setuptools):\n"
        + done.stdout[-3000:]
        + done.stderr[-3000:]
    )
    wheels = list(out.glob("*.whl"))
    sdists = list(out.glob("*.tar.gz"))
    assert len(wheels) == 1 and len(sdists) == 1, sorted(p.name for p in out.iterdir())
    return {"wheel": wheels[0], "sdist": sdists[0]}


@pytest.fixture(scope="module")
def wheel_names(built) -> set[str]:
    with zipfile.ZipFile(built["wheel"]) as wheel:
        return set(wheel.namelist())


@pytest.fixture(scope="module")
def metadata(built):
    with zipfile.ZipFile(built["wheel"]) as wheel:
        text = wheel.read(f"exopin-{VERSION}.dist-info/METADATA").decode()
    return email.parser.Parser().parsestr(text)


@pytest.fixture(scope="module")
def site(built, tmp_path_factory) -> Path:
    """The wheel unpacked as pip installs a pure-Python wheel: into a folder on the path."""
    folder = tmp_path_factory.mktemp("site-packages")
    with zipfile.ZipFile(built["wheel"]) as wheel:
        wheel.extractall(folder)
    return folder


# The configuration --------------------------------------------------------------------------


def test_every_folder_of_the_package_is_listed_in_pyproject():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    folders = {
        ".".join(p.relative_to(ROOT / "src").parts)
        for p in (ROOT / "src" / "exopin").rglob("*")
        if p.is_dir() and p.name != "__pycache__" and any(f.is_file() for f in p.iterdir())
    } | {"exopin"}
    missing = folders - listed
    assert not missing, f"add {sorted(missing)} to [tool.setuptools] packages in pyproject.toml"
    mapped = PYPROJECT["tool"]["setuptools"]["package-dir"]
    assert mapped == {"": "src", "exopin.share.urdf": "urdf", "exopin.share.configs": "configs"}


def test_core_dependencies_leave_studies_to_their_extra():
    project = PYPROJECT["project"]
    core = {_name(r) for r in project["dependencies"]}
    assert not core & set(STUDY_ONLY), "optuna and dask belong to the studies extra"
    # simulate (with --viz, --print-config and its progress bar) and design need these
    assert {"pin", "cvxpy", "clarabel", "meshcat", "yourdfpy", "tqdm", "tomlkit"} <= core
    extras = project["optional-dependencies"]
    assert {_name(r) for r in extras["studies"]} == {"optuna", "dask"}
    assert any("distributed" in r for r in extras["studies"])
    assert {_name(r) for r in extras["docs"]} == {"mkdocs", "mkdocstrings", "mkdocstrings-python"}
    assert {_name(r) for r in extras["notebooks"]} == {"nbclient", "nbformat", "ipykernel"}
    test = " ".join(extras["test"])
    assert {_name(r) for r in extras["lab"]} == {"ezc3d"}
    needs = ("studies", "docs", "notebooks", "lab", "pytest", "hypothesis", "build", "setuptools")
    for needed in needs:
        assert needed in test, f"the test extra must bring {needed}"
    assert project["scripts"] == {"exopin": "exopin.cli.main:main"}


# The wheel ----------------------------------------------------------------------------------


def test_the_wheel_carries_every_module_and_every_shipped_file(wheel_names):
    expected = {
        "exopin/" + p.relative_to(ROOT / "src" / "exopin").as_posix()
        for p in _source_files(ROOT / "src" / "exopin")
    }
    for folder in ("urdf", "configs"):
        expected |= {
            f"exopin/share/{folder}/" + p.relative_to(ROOT / folder).as_posix()
            for p in _source_files(ROOT / folder)
        }
    missing = expected - wheel_names
    assert not missing, f"the wheel lacks {sorted(missing)}"
    # the data the brief names, spelled out (a glob above could match nothing)
    for name in (
        "exopin/share/urdf/exo_leg_3dof.urdf",
        "exopin/share/urdf/exo_leg_2dof_sagittal.urdf",
        "exopin/share/urdf/exo_leg_4dof_ankle.urdf",
        "exopin/share/configs/rule_gains.toml",
        "exopin/configs/default.toml",
        "exopin/configs/tuned_gains.toml",
        "exopin/data/gait/schwartz2008_angles.csv",
        "exopin/data/gait/opensim/normal.mot",
        "exopin/py.typed",
        f"exopin-{VERSION}.dist-info/licenses/LICENSE",
    ):
        assert name in wheel_names, name


def test_the_wheel_carries_nothing_else(wheel_names):
    dist_info = f"exopin-{VERSION}.dist-info/"
    stray = sorted(n for n in wheel_names if not n.startswith(("exopin/", dist_info)))
    assert not stray, f"outside the package: {stray}"
    for bad in ("tests/", "results/", "scripts/", "docs/", "__pycache__", ".pyc", "egg-info"):
        assert not [n for n in wheel_names if bad in n], bad


def test_the_wheel_declares_the_command(built):
    with zipfile.ZipFile(built["wheel"]) as wheel:
        entry_points = wheel.read(f"exopin-{VERSION}.dist-info/entry_points.txt").decode()
    assert "[console_scripts]" in entry_points
    assert "exopin = exopin.cli.main:main" in entry_points


def test_the_command_the_wheel_declares_is_in_it(built, wheel_names):
    import ast

    assert "exopin/cli/main.py" in wheel_names, "the console script's module is missing"
    with zipfile.ZipFile(built["wheel"]) as wheel:
        tree = ast.parse(wheel.read("exopin/cli/main.py").decode())
    functions = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
    assert "main" in functions


def test_the_wheel_metadata_lists_the_core_and_the_extras(metadata):
    assert metadata["Name"] == "exopin" and metadata["Version"] == VERSION
    assert metadata["License-Expression"] == "BSD-3-Clause"
    requires = metadata.get_all("Requires-Dist")
    core = {_name(r) for r in requires if "extra ==" not in r}
    assert core == {_name(r) for r in PYPROJECT["project"]["dependencies"]}
    assert not core & set(STUDY_ONLY)
    extras = set(metadata.get_all("Provides-Extra"))
    assert extras == {"studies", "docs", "notebooks", "lab", "test", "all", "dev"}
    assert {_name(r) for r in requires if 'extra == "lab"' in r} == {"ezc3d"}
    studies = {_name(r) for r in requires if 'extra == "studies"' in r}
    assert studies == {"optuna", "dask"}


def test_the_sdist_carries_the_data_and_the_release_files(built):
    import tarfile

    with tarfile.open(built["sdist"]) as sdist:
        names = {n.split("/", 1)[1] for n in sdist.getnames() if "/" in n}
    for name in (
        "LICENSE",
        "CHANGELOG.md",
        "CITATION.cff",
        "pyproject.toml",
        "urdf/exo_leg_3dof.urdf",
        "configs/rule_gains.toml",
    ):
        assert name in names, name


# The installed wheel, outside the checkout --------------------------------------------------

_INSTALLED_RUN = textwrap.dedent(
    """
    import json, sys
    from pathlib import Path

    import exopin
    from exopin.io import shipped
    from exopin.io.config import load_config
    from exopin.model.robot import default_urdf, load_robot
    from exopin.reference import load_reference
    from exopin.simulation.comparison import run_comparison

    config = load_config(overrides={"scenario.duration": 0.2})
    robot = load_robot(default_urdf())
    example = load_config("configs/exo_leg_2dof_sagittal.toml")
    references = [
        type(load_reference(name, robot.joint_names)).__name__
        for name in ("natural", "opensim:normal")
    ]
    comparison = run_comparison(config, ["imp-asmc"], workers=1)
    print(json.dumps({
        "package": exopin.__file__,
        "version": exopin.__version__,
        "shipped_root": str(shipped.shipped_root()),
        "default_urdf": str(default_urdf()),
        "config_urdf": config["robot"]["urdf"],
        "example_urdf": example["robot"]["urdf"],
        "joints": list(robot.joint_names),
        "references": references,
        "ran": sorted(comparison.metrics),
    }))
    """
)


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def test_an_installed_wheel_finds_its_data_from_any_folder(site, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = dict(
        os.environ,
        PYTHONPATH=str(site),  # ahead of the checkout's editable install
        PYTHONDONTWRITEBYTECODE="1",
        EXOPIN_CACHE_DIR=str(tmp_path / "cache"),
        MPLBACKEND="Agg",
    )
    before = _files(site / "exopin")
    done = subprocess.run(
        [sys.executable, "-c", _INSTALLED_RUN],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    package = site / "exopin"
    assert Path(seen["package"]).parent == package, "the test ran the checkout, not the wheel"
    assert seen["version"] == VERSION  # read from the installed metadata
    assert Path(seen["shipped_root"]) == package / "share"
    assert Path(seen["default_urdf"]) == package / "share" / "urdf" / "exo_leg_3dof.urdf"
    assert Path(seen["config_urdf"]) == package / "share" / "urdf" / "exo_leg_3dof.urdf"
    assert Path(seen["example_urdf"]) == package / "share" / "urdf" / "exo_leg_2dof_sagittal.urdf"
    assert seen["joints"] == ["hip_abduction", "hip_flexion", "knee_flexion"]
    assert seen["references"] == ["GaitTrajectory", "GaitTrajectory"]
    assert seen["ran"] == ["imp-asmc"]
    assert not list(elsewhere.iterdir()), "the run wrote into the working directory"
    # the "done when": the command, from a folder outside the checkout
    command = [sys.executable, "-m", "exopin", "simulate", "--controller", "imp-asmc"]
    done = subprocess.run(
        [*command, "--duration", "0.3", "--out", "out"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert json.loads((elsewhere / "out" / "metrics.json").read_text())
    assert _files(package) == before, "something was written inside the installed package"
    assert list((tmp_path / "cache").glob("impedance-default-*.npz")), "the design was not cached"


def test_a_checkout_finds_its_data_from_any_folder(tmp_path):
    program = textwrap.dedent(
        """
        import json
        from exopin.io.config import load_config
        from exopin.model.robot import default_urdf
        print(json.dumps([str(default_urdf()), load_config("configs/rule_gains.toml")["robot"]
                          ["urdf"]]))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", program], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-3000:]
    urdf, config_urdf = json.loads(done.stdout)
    assert Path(urdf) == ROOT / "urdf" / "exo_leg_3dof.urdf"
    assert Path(config_urdf) == ROOT / "urdf" / "exo_leg_3dof.urdf"


def test_a_config_file_of_the_working_directory_wins_over_the_shipped_one(tmp_path, monkeypatch):
    from exopin.io.config import config_file, load_config

    (tmp_path / "configs").mkdir()
    mine = tmp_path / "configs" / "rule_gains.toml"
    mine.write_text("[scenario]\nseed = 41\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert config_file("configs/rule_gains.toml") == Path("configs/rule_gains.toml")
    assert load_config("configs/rule_gains.toml")["scenario"]["seed"] == 41
    with pytest.raises(ExopinError, match="configs/no_such.toml' does not exist"):
        load_config("configs/no_such.toml")


# The studies' optional dependencies ---------------------------------------------------------

_BLOCKED_IMPORTS = textwrap.dedent(
    """
    import importlib, pkgutil, sys
    for name in {blocked!r}:
        sys.modules[name] = None  # import optuna -> ImportError, as if it were not installed
    import exopin
    failed = []
    for module in pkgutil.walk_packages(exopin.__path__, "exopin."):
        try:
            importlib.import_module(module.name)
        except Exception as exc:
            failed.append(f"{{module.name}}: {{type(exc).__name__}}: {{exc}}")
    print("\\n".join(failed))
    sys.exit(1 if failed else 0)
    """
)


def test_every_module_imports_without_the_studies_extra():
    program = _BLOCKED_IMPORTS.format(blocked=STUDY_ONLY)
    done = subprocess.run(
        [sys.executable, "-c", program],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, MPLBACKEND="Agg"),
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]


#: Libraries slow to import that no package needs at import time (and a run never needs cvxpy).
_SLOW_IMPORTS = ("cvxpy", "scipy.stats", "scipy.signal")

_RUN_WITHOUT = textwrap.dedent(
    """
    import sys
    import exopin, exopin.api, exopin.cli.main, exopin.impedance, exopin.reports, exopin.studies
    print(sorted(m for m in {slow!r} if m in sys.modules))
    exopin.simulate("asmc", duration=0.05, seed=1)
    print(sorted(m for m in {slow!r} if m in sys.modules))
    """
)


def test_the_packages_import_without_the_slow_libraries_and_a_run_does_not_need_cvxpy():
    done = subprocess.run(
        [sys.executable, "-c", _RUN_WITHOUT.format(slow=_SLOW_IMPORTS)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, MPLBACKEND="Agg"),
    )
    assert done.returncode == 0, done.stderr[-3000:]
    after_import, after_run = done.stdout.splitlines()[-2:]
    assert after_import == "[]"  # cvxpy, scipy.stats and scipy.signal wait for what needs them
    # a run draws its disturbance's coloured noise with scipy.signal; it never solves an SDP
    assert after_run == "['scipy.signal', 'scipy.stats']"


def test_tuning_without_optuna_says_which_extra_to_install(monkeypatch):
    from exopin.io.config import load_config
    from exopin.studies.tuning import tune_controller

    monkeypatch.setitem(sys.modules, "optuna", None)
    with pytest.raises(MissingExtra) as caught:
        tune_controller("ctc", load_config())
    assert EXTRA_HINT in str(caught.value) and "optuna" in str(caught.value)
    assert isinstance(caught.value, ImportError)  # `except ImportError` keeps working


def test_a_dask_cluster_without_distributed_says_which_extra_to_install(monkeypatch):
    from exopin.studies.executor import DaskBackend, open_backend

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(
        MissingExtra, match=r"needs the studies extra: pip install 'exopin\[studies\]'"
    ):
        DaskBackend("local", workers=1)
    with pytest.raises(MissingExtra, match="distributed"):
        open_backend(workers=1, scheduler="local")


# The release files --------------------------------------------------------------------------


def test_the_citation_and_the_changelog_name_this_version():
    import yaml

    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert citation["cff-version"] == "1.2.0" and citation["type"] == "software"
    assert citation["version"] == VERSION
    assert citation["license"] == PYPROJECT["project"]["license"] == "BSD-3-Clause"
    paper = citation["references"][0]
    assert paper["title"].startswith("Model-free adaptive variable impedance control")
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert f"## [{VERSION}]" in changelog
    assert "Copyright (c) 2026, the exopin developers" in (ROOT / "LICENSE").read_text()


def test_the_changelog_table_of_moved_modules_points_at_modules_that_exist():
    import importlib.util
    import re

    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    rows = re.findall(
        r"^\| `(exopin[\w.]*)`(?: \(package\))? \| `(exopin[\w.]*)` \|$", changelog, re.M
    )
    assert len(rows) > 40, "the table of moved modules is missing"
    for old, new in rows:
        assert importlib.util.find_spec(new) is not None, f"{old} -> {new}: {new} does not exist"
        if new.startswith(old + "."):
            continue  # a module that became a package of that name (exopin.cli, exopin.simulation)
        parent = old.rsplit(".", 1)[0]
        if importlib.util.find_spec(parent) is not None:
            assert importlib.util.find_spec(old) is None, f"{old} still exists: it did not move"


def test_exopin_tune_without_optuna_is_one_line_before_any_progress(tmp_path, monkeypatch, capsys):
    from exopin.cli.common import execute
    from exopin.cli.main import main

    monkeypatch.setitem(sys.modules, "optuna", None)
    monkeypatch.chdir(tmp_path)
    status = execute(main, ["tune", "--controller", "ctc", "--trials", "2", "--out", "t.toml"])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and EXTRA_HINT in err  # no bar
    assert list(tmp_path.iterdir()) == []
