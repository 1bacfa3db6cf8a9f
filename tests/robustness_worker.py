"""One ``morphenv.robustness.robustness`` study from a JSON spec (argv[1]) for test_robustness's
SIGKILL test: ``sleep`` slows every evaluate_runs call down (s) so the test can kill it mid-study."""

from __future__ import annotations

import json
import sys
import time

from morphenv import evaluation
from morphenv.robustness import robustness

if __name__ == "__main__":
    spec = json.loads(sys.argv[1])
    pause = spec.pop("sleep", 0.0)
    inner = evaluation.evaluate_runs

    def slow(*args, **kwargs):
        time.sleep(pause)
        return inner(*args, **kwargs)

    evaluation.evaluate_runs = slow
    robustness(**spec)
