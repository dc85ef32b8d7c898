"""hosm.isolation, the one process-isolation helper (sweep points, reproduce rows, Ecos runs,
the misuse soak): a crash is an outcome naming the signal, never the caller's death."""
import signal

import pytest

pytestmark = pytest.mark.integration  # child processes: about 2 s each on a loaded machine


from hosm.isolation import ChildFailed, call, run_function  # noqa: E402


def test_a_value_comes_back_and_the_child_prints_what_it_likes():
    o = run_function("helpers.isolation_targets:double", (21,))
    assert (o.crashed, o.has_value, o.value) == (False, True, 42)
    assert "a line of the child's own" in o.stdout
    assert call("helpers.isolation_targets:double", (2,)) == 4


def test_a_crash_names_the_signal():
    o = run_function("helpers.isolation_targets:segfault")
    assert o.crashed and o.returncode == -signal.SIGSEGV and not o.has_value
    assert o.how() == "killed by signal SIGSEGV"
    with pytest.raises(ChildFailed, match=r"^the probe crashed \(killed by signal SIGSEGV\)"):
        call("helpers.isolation_targets:segfault", what="the probe")


def test_a_crash_at_exit_after_the_result_is_still_a_crash():
    o = run_function("helpers.isolation_targets:abort_after_result")
    assert o.value == "written" and o.crashed and o.how() == "killed by signal SIGABRT"
    with pytest.raises(ChildFailed, match="SIGABRT"):
        call("helpers.isolation_targets:abort_after_result")


def test_the_functions_own_exception_is_raised_as_it_is():
    with pytest.raises(KeyError, match="no such key"):
        call("helpers.isolation_targets:raises")


def test_a_timeout_kills_the_child():
    o = run_function("helpers.isolation_targets:sleeps", timeout=1.0)
    assert o.timed_out and o.crashed and o.how() == "no result after 1 s, killed"
    with pytest.raises(ChildFailed, match=r"timed out \(no result after 1 s, killed\)"):
        call("helpers.isolation_targets:sleeps", timeout=1.0)
