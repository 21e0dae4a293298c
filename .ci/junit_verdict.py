"""Print 'pass' if a pytest JUnit XML report ran tests (not all skipped) with no failures or
errors, else 'fail'."""

import sys
import xml.etree.ElementTree as ET

root = ET.parse(sys.argv[1]).getroot()
suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
tests = sum(int(s.get("tests", 0)) for s in suites)
bad = sum(int(s.get("failures", 0)) + int(s.get("errors", 0)) for s in suites)
skipped = sum(int(s.get("skipped", 0)) for s in suites)
print("pass" if tests - skipped > 0 and bad == 0 else "fail")
sys.exit(0)
