#!/usr/bin/env python3
"""Fails when a Catch2 TEST_CASE name holds a ';' or starts with '-'.

CTest splits test names at ';' (catch_discover_tests passes them as a CMake list), so such a test
is discovered as two names, neither of which matches a test case: it runs nothing and still
"passes". A name that starts with '-' is read by the Catch executable as an option when CTest runs
it ("Unrecognised token"), so it fails under CTest while it passes when run by tag.
Usage: check_test_names.py DIR [DIR ...]
"""
import pathlib
import re
import sys

CASE = re.compile(r'TEST_CASE\(\s*((?:"(?:[^"\\]|\\.)*"\s*)+)')
PART = re.compile(r'"((?:[^"\\]|\\.)*)"')

bad, seen = [], 0
for root in sys.argv[1:]:
    for path in sorted(pathlib.Path(root).rglob("*.cpp")):
        text = path.read_text(encoding="utf-8")
        for m in CASE.finditer(text):
            seen += 1
            name = "".join(PART.findall(m.group(1)))
            line = text.count("\n", 0, m.start()) + 1
            if ";" in name:
                bad.append(f"{path}:{line}: test name holds ';' (CTest would run nothing): {name}")
            if name.startswith("-"):
                bad.append(f"{path}:{line}: test name starts with '-' (Catch would read it as an option): {name}")
if bad:
    print("\n".join(bad), file=sys.stderr)
    sys.exit(1)
if seen == 0:
    print("error: no TEST_CASE found", file=sys.stderr)
    sys.exit(1)
print(f"{seen} test names, none with ';' or a leading '-'")
