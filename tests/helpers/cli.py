"""The CLI's bad-input contract: one line ``hosm: error: ...``, exit status 2, no traceback."""
import re


def one_line_error(rc, err, pattern):
    """Assert that a run of the hosm command (exit status ``rc``, standard error ``err``)
    refused its input with exit status 2 and one ``hosm: error:`` line matching ``pattern``."""
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("hosm: error:")]
    assert len(lines) == 1, err
    assert re.search(pattern, lines[0]), lines[0]
