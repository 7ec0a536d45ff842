"""Start-up: ``import fricjam`` and ``fricjam --help`` load none of the heavy libraries, and
``fricjam info`` no compiler; each command imports what it needs when it runs (no timings here:
they are measured in benchmarks/README.md)."""

import subprocess
import sys

HEAVY = ("numba", "scipy", "matplotlib", "pandas", "dask", "h5py", "xarray")


def loaded_after(code):
    """The heavy modules in ``sys.modules`` after running ``code`` in a fresh interpreter."""
    probe = (f"import sys\n{code}\n"
             f"print('loaded:', *(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return set(out.stdout.splitlines()[-1].split()[1:])


def test_import_fricjam_is_light():
    assert loaded_after("import fricjam") == set()


def test_help_imports_no_heavy_library():
    code = ("from fricjam.cli import main\n"
            "for args in (['--help'], ['pack', '--help'], ['study', 'run', '--help']):\n"
            "    try:\n        main(args)\n    except SystemExit:\n        pass")
    assert loaded_after(code).isdisjoint({"numba", "matplotlib", "dask", "pandas", "xarray"})
    assert loaded_after("from fricjam.cli import main\ntry:\n    main(['--help'])\n"
                        "except SystemExit:\n    pass") == set()


def test_info_needs_no_compiler(frictional_packing, tmp_path):
    path = tmp_path / "p.h5"
    frictional_packing.save(path)
    loaded = loaded_after(f"from fricjam.cli import main\nmain(['info', {str(path)!r}])")
    assert "h5py" in loaded and loaded.isdisjoint({"numba", "matplotlib", "dask"})


def test_the_lazy_root_gives_every_public_name():
    """Every name of ``fricjam.__all__`` resolves, and an unknown one is an AttributeError."""
    import pytest

    import fricjam

    for name in fricjam.__all__:
        assert getattr(fricjam, name) is not None, name
    assert "prepare" in dir(fricjam)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        fricjam.nope
