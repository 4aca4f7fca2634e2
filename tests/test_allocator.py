"""The module's allocator settings (crates/python/src/allocator.rs): mimalloc's purge delay is
raised at import so that a batch reuses the memory the batch before it freed, and a purge delay
the user sets in the environment is kept."""

from __future__ import annotations

import os
import subprocess
import sys

from adaptarm import _core


def test_the_purge_delay_is_ten_seconds_unless_the_environment_sets_it() -> None:
    options = _core.allocator_options()
    # mimalloc's own names and values (its listing), not a number the module assumes
    assert "purge_delay" in options and "arena_purge_mult" in options
    if "MIMALLOC_PURGE_DELAY" not in os.environ and "MIMALLOC_RESET_DELAY" not in os.environ:
        assert options["purge_delay"] == 10_000


def test_a_purge_delay_in_the_environment_is_the_users_choice() -> None:
    env = dict(os.environ, MIMALLOC_PURGE_DELAY="7")
    code = "from adaptarm import _core; print(_core.allocator_options()['purge_delay'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "7"
