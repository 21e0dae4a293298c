"""Build dist/CarbodyVertical.fmu: ``python build_fmu.py [--out DIR]`` (= ``fmu-carbody build``)."""

import sys

from fmu_carbody.cli import build_main

if __name__ == "__main__":
    sys.exit(build_main())
