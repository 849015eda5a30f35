"""systems/common/kernel_cache.py: a cached kernel that compiles in another
module's kernel follows that module's changes (numba alone would keep the
old code), and is not compiled again while nothing changed."""

import subprocess
import sys
import textwrap
import time

CALLER = """
import sys

import numba
import callee
from coopmanip.systems.common.kernel_cache import follow_dependencies

@numba.njit(cache=True)
def caller(x):
    return 2.0 * callee.callee(x)

if sys.argv[1:] == ["guard"]:
    follow_dependencies([caller], [callee])
print(caller(1.0), caller.stats.cache_hits)
"""


def run(folder, guard):
    # The caller's file is written once: rewriting it would recompile it anyway.
    if not (folder / "caller.py").exists():
        (folder / "caller.py").write_text(CALLER)
    done = subprocess.run([sys.executable, "caller.py", *(["guard"] if guard else [])], cwd=folder, capture_output=True, text=True, timeout=300,
                          check=True)
    value, hits = done.stdout.split(" ", 1)
    return float(value), hits.strip()


def write_callee(folder, constant):
    (folder / "callee.py").write_text(textwrap.dedent(f"""
        import numba

        @numba.njit(cache=True)
        def callee(x):
            return x + {constant}
        """))


def test_a_caller_follows_its_callee_and_stays_cached_otherwise(tmp_path):
    write_callee(tmp_path, 1.0)
    assert run(tmp_path, guard=True)[0] == 4.0
    value, hits = run(tmp_path, guard=True)
    assert value == 4.0 and hits != "Counter()"  # loaded from the cache, not compiled again
    time.sleep(0.05)  # the callee's file strictly newer than the caller's cache
    write_callee(tmp_path, 2.0)
    # Without the guard numba keeps the old callee inside the caller ...
    assert run(tmp_path, guard=False)[0] == 4.0
    # ... with it the caller is compiled again: 2 (1 + 2).
    assert run(tmp_path, guard=True)[0] == 6.0
    assert run(tmp_path, guard=True)[0] == 6.0
