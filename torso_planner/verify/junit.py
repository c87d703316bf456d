"""The JUnit XML report of ``torso check``: one test case per check family."""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from torso_planner.verify.check import CheckResult


def write_junit(result: CheckResult, path, name: str) -> Path:
    """A JUnit XML report: one test case per check family, failures carrying the first violations."""
    path = Path(path)
    cases = []
    for family, count in result.checks.items():
        if count:
            msgs = [v.message for v in result.violations if v.family == family][:10]
            body = escape("\n".join(msgs))
            cases.append(f'    <testcase classname="torso.check" name={quoteattr(family)}>\n'
                         f'      <failure message={quoteattr(msgs[0])}>{body}</failure>\n    </testcase>')
        else:
            cases.append(f'    <testcase classname="torso.check" name={quoteattr(family)}/>')
    failures = sum(1 for c in result.checks.values() if c)
    xml = (f'<?xml version="1.0" encoding="UTF-8"?>\n<testsuites>\n'
           f'  <testsuite name={quoteattr("torso check " + name)} tests="{len(result.checks)}" failures="{failures}" '
           f'errors="0" time="{result.elapsed_s:.4f}">\n' + "\n".join(cases) + "\n  </testsuite>\n</testsuites>\n")
    path.write_text(xml)
    return path
