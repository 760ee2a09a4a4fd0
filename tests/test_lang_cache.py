"""The LALR tables Lark builds are kept in the user's cache folder and survive a damaged file."""

from __future__ import annotations

import os
import stat
import subprocess
import sys

import pytest

CHECK_AGENTS = (
    "from importlib import resources\n"
    "from aop.lang import check_files\n"
    "folder = resources.files('aop.agents')\n"
    "programs, diagnostics = check_files([str(folder.joinpath(n + '.aop')) for n in ('pilot', 'mapper', 'sonar')])\n"
    "print(len(programs), len(diagnostics))\n"
)


def check_in_fresh_process(cache_dir: str, **extra_env: str) -> str:
    env = {**os.environ, "AOP_CACHE_DIR": cache_dir, **extra_env}
    done = subprocess.run([sys.executable, "-c", CHECK_AGENTS], env=env, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_tables_are_cached_in_the_given_folder_and_reused(tmp_path):
    assert check_in_fresh_process(str(tmp_path)) == "3 0"
    [cache] = list(tmp_path.iterdir())
    assert cache.name.startswith("grammar-lark") and cache.stat().st_size > 1000
    stamp = cache.stat().st_mtime_ns
    assert check_in_fresh_process(str(tmp_path)) == "3 0"
    assert cache.stat().st_mtime_ns == stamp            # loaded, not rebuilt


def test_a_damaged_cache_file_is_rebuilt(tmp_path):
    check_in_fresh_process(str(tmp_path))
    [cache] = list(tmp_path.iterdir())
    cache.write_bytes(b"not a pickle\n")
    assert check_in_fresh_process(str(tmp_path)) == "3 0"
    assert cache.stat().st_size > 1000


def test_the_default_folder_is_under_the_user_cache_home(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "AOP_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    done = subprocess.run([sys.executable, "-c", CHECK_AGENTS], env=env, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "3 0", done.stderr
    assert [p.name for p in (tmp_path / "aop").iterdir()][0].startswith("grammar-lark")


def test_an_empty_setting_turns_the_cache_off(tmp_path):
    assert check_in_fresh_process("", XDG_CACHE_HOME=str(tmp_path)) == "3 0"
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------ a cache to distrust

def cache_file(folder) -> "os.PathLike":
    [path] = [p for p in folder.iterdir() if p.name.startswith("grammar-lark")]
    return path


def test_the_cache_is_json_and_a_planted_pickle_never_runs(tmp_path):
    import pickle

    marker = tmp_path / "RAN"

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))
    check_in_fresh_process(str(tmp_path))
    path = cache_file(tmp_path)
    assert path.read_bytes().startswith(b"{")                # JSON, not a pickle
    evil = pickle.dumps(Payload())
    path.write_bytes(evil)
    # also where Lark's own pickle cache would look, and with a hash line before the pickle
    (tmp_path / path.name.replace(".json", ".cache")).write_bytes(b"0" * 64 + b"\n" + evil)
    assert check_in_fresh_process(str(tmp_path)) == "3 0"
    assert not marker.exists()
    assert path.read_bytes().startswith(b"{")                # rebuilt and stored again


def test_the_folder_is_made_private(tmp_path):
    folder = tmp_path / "new" / "aop"
    check_in_fresh_process(str(folder))
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700


@pytest.mark.skipif(os.geteuid() != 0, reason="giving a file to another user needs root")
def test_a_cache_file_of_another_user_is_not_loaded(tmp_path):
    check_in_fresh_process(str(tmp_path))
    path = cache_file(tmp_path)
    os.chown(path, 4242, 4242)
    assert check_in_fresh_process(str(tmp_path)) == "3 0"
    assert path.stat().st_uid == os.geteuid()               # replaced by our own, not read


def test_a_cache_file_another_user_owns_is_refused_by_the_check(tmp_path, monkeypatch):
    from aop.lang import grammar_cache
    check_in_fresh_process(str(tmp_path))
    path = cache_file(tmp_path)
    assert grammar_cache._read(str(path)) is not None
    monkeypatch.setattr(grammar_cache.os, "geteuid", lambda: os.getuid() + 4242)
    assert grammar_cache._read(str(path)) is None
    assert not grammar_cache.usable_folder(str(tmp_path))


def test_a_group_writable_cache_file_is_not_loaded(tmp_path):
    from aop.lang import grammar_cache
    check_in_fresh_process(str(tmp_path))
    path = cache_file(tmp_path)
    os.chmod(path, 0o620)
    assert grammar_cache._read(str(path)) is None
    assert check_in_fresh_process(str(tmp_path)) == "3 0"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600       # rebuilt under a new, private file


def test_a_symlink_at_the_cache_path_is_not_followed(tmp_path):
    from aop.lang import grammar_cache
    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    victim = tmp_path / "victim"
    victim.write_text("keep me\n")
    link = folder / os.path.basename(grammar_cache.cache_path(str(folder)))
    link.symlink_to(victim)
    assert check_in_fresh_process(str(folder)) == "3 0"
    assert victim.read_text() == "keep me\n"
    assert not link.is_symlink() and link.read_bytes().startswith(b"{")


def test_a_symlinked_or_world_writable_folder_is_not_used(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)
    assert check_in_fresh_process(str(shared)) == "3 0"
    assert list(shared.iterdir()) == []
    real = tmp_path / "real"
    real.mkdir(mode=0o700)
    (tmp_path / "link").symlink_to(real)
    assert check_in_fresh_process(str(tmp_path / "link")) == "3 0"
    assert list(real.iterdir()) == []
