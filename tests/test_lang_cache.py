"""The LALR tables Lark builds are kept in the user's cache folder and survive a damaged file."""

from __future__ import annotations

import os
import subprocess
import sys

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
