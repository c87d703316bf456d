"""The JUnit XML report of ``torso check``: one test suite per file, one test case per check family.

A file that could not be read is a suite with one ``read`` test case carrying an ``<error>``.
"""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from torso_planner.verify.check import CheckResult

CLASSNAME = "torso.check"


def _suite(name: str, result: CheckResult | str) -> str:
    """One ``<testsuite>`` of a file: its checks, or (``result`` a message) the error that stopped its reading."""
    title = quoteattr("torso check " + name)
    if isinstance(result, str):
        return (f'  <testsuite name={title} tests="1" failures="0" errors="1" time="0">\n'
                f'    <testcase classname="{CLASSNAME}" name="read">\n'
                f'      <error message={quoteattr(result)}>{escape(result)}</error>\n    </testcase>\n  </testsuite>')
    cases = []
    for family, count in result.checks.items():
        if count:
            msgs = [v.message for v in result.violations if v.family == family][:10]
            body = escape("\n".join(msgs))
            cases.append(f'    <testcase classname="{CLASSNAME}" name={quoteattr(family)}>\n'
                         f'      <failure message={quoteattr(msgs[0])}>{body}</failure>\n    </testcase>')
        else:
            cases.append(f'    <testcase classname="{CLASSNAME}" name={quoteattr(family)}/>')
    failures = sum(1 for c in result.checks.values() if c)
    return (f'  <testsuite name={title} tests="{len(result.checks)}" failures="{failures}" '
            f'errors="0" time="{result.elapsed_s:.4f}">\n' + "\n".join(cases) + "\n  </testsuite>")


def write_junit(entries, path, name: str | None = None) -> Path:
    """Write the report of ``entries``, ``(name, CheckResult or error message)`` pairs in order, to ``path``.

    ``write_junit(result, path, name)``, one ``CheckResult`` and its file's name, writes the same report
    of that one file (the call before several files could be checked at once)."""
    if isinstance(entries, CheckResult):
        entries = [(name if name is not None else "trajectory", entries)]
    path = Path(path)
    suites = [_suite(name, result) for name, result in entries]
    path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<testsuites>\n' + "\n".join(suites) + "\n</testsuites>\n")
    return path
