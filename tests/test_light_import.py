"""`import sparsescan` is light (issue 19): the public names load on first use (SPEC 1), and the
core needs none of the extras (the command line, plotting, point clouds)."""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("scipy", "matplotlib", "click", "tqdm", "plyfile", "pypcd4", "pywt", "imageio", "dask")


def _loaded_after(code: str) -> set[str]:
    probe = f"import sys\n{code}\nprint(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return set(out.split())


def test_import_sparsescan_loads_no_submodule_and_no_heavy_package():
    loaded = _loaded_after("import sparsescan")
    assert not {name for name in loaded if name.split(".")[0] in HEAVY}
    assert {name for name in loaded if name.startswith("sparsescan.")} <= {"sparsescan._version"}


@pytest.mark.parametrize("name", ["Acquisition", "Scene", "SimulatedLidar", "Stage", "budget", "load_scene", "mse",
                                  "psnr", "reconstruct", "rmse", "sample", "scene_from_array", "SAMPLERS",
                                  "__version__"])
def test_each_public_name_loads_on_first_use(name):
    import sparsescan

    assert name in dir(sparsescan) and name in sparsescan.__all__
    assert getattr(sparsescan, name) is not None


def test_an_unknown_name_is_an_attribute_error():
    import sparsescan

    with pytest.raises(AttributeError, match="no_such_name"):
        sparsescan.no_such_name  # noqa: B018


def test_sampling_and_reconstructing_need_no_extra():
    """The library's main job, with the extras' packages made unimportable."""
    blocked = ", ".join(repr(name) for name in ("matplotlib", "click", "tqdm", "plyfile", "pypcd4", "dask"))
    code = (f"import sys\nfor name in ({blocked},):\n    sys.modules[name] = None\n"
            "import sparsescan\nscene = sparsescan.load_scene()\n"
            "acq = sparsescan.sample(scene, 'knn', ratio=0.2, rng=1)\n"
            "depth, info = sparsescan.reconstruct(acq, method='biharmonic')\n"
            "assert sparsescan.psnr(depth, scene.depth, mask=scene.valid) > 25\n")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)


def test_a_missing_extra_names_the_extra_to_install():
    code = ("import sys\nsys.modules['matplotlib'] = None\n"
            "from sparsescan.extras import MissingExtraError, import_extra\n"
            "try:\n    import_extra('matplotlib.pyplot', purpose='drawing')\n"
            "except MissingExtraError as exc:\n    print(exc)\n")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert "drawing needs the package matplotlib: pip install 'sparsescan[plot]'" in out


def test_the_command_without_its_extra_says_which_to_install():
    code = "import sys\nsys.modules['click'] = None\nimport sparsescan.cli\n"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 1
    assert result.stderr.strip() == "sparsescan's command line needs the 'cli' extra: pip install 'sparsescan[cli]'"


def test_import_extra_refuses_a_package_of_no_extra():
    from sparsescan.extras import import_extra

    with pytest.raises(ValueError, match="module must belong to one of"):
        import_extra("numpy", purpose="x")


def test_python_m_sparsescan_is_the_command():
    result = subprocess.run([sys.executable, "-m", "sparsescan", "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.startswith("sparsescan, version ")
