"""``python -m fmu_carbody.cli``: the console script ``fmu-carbody``."""

from . import run

if __name__ == "__main__":  # pragma: no cover
    run()
