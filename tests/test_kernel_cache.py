"""numba's kernel cache: one directory per state of the solvers' sources, under a user's own NUMBA_CACHE_DIR too."""
import os

from cosim_common import kernel_cache


def test_a_changed_source_gets_a_cache_directory_of_its_own(tmp_path, monkeypatch):
    for package in kernel_cache.KERNEL_PACKAGES:
        (tmp_path / package / "contacts").mkdir(parents=True)
        (tmp_path / package / "contacts" / "pair.py").write_text("x = 1\n")
    monkeypatch.setattr(kernel_cache, "ROOT", tmp_path)
    before = kernel_cache.source_hash()
    assert kernel_cache.source_hash() == before
    (tmp_path / "fem_solver" / "contacts" / "pair.py").write_text("x = 2\n")
    assert kernel_cache.source_hash() != before

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    kernel_cache.use_cache_per_source()
    path = tmp_path / "cache" / "dem-fem-cosim" / "numba" / kernel_cache.source_hash()
    assert os.environ["NUMBA_CACHE_DIR"] == str(path) and path.is_dir()


def test_a_users_numba_cache_dir_holds_a_directory_per_state_of_the_sources(tmp_path, monkeypatch):
    """A developer's NUMBA_CACHE_DIR per worktree: an edited law module must not leave its callers' cached
    kernels standing (numba checks only the stamp of the file a kernel is defined in); a solver process started
    by the master inherits the choice and keeps it."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    kernel_cache.use_cache_per_source()
    chosen = tmp_path / "mine" / kernel_cache.source_hash()
    assert os.environ["NUMBA_CACHE_DIR"] == str(chosen) and chosen.is_dir()
    kernel_cache.use_cache_per_source()
    assert os.environ["NUMBA_CACHE_DIR"] == str(chosen)
    assert not (tmp_path / "cache").exists()
