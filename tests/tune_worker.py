"""One ``morphenv.tuning.run.tune`` from a JSON spec (argv[1]), for test_tune's multi-process
tests: suites by name, ``val_suite_head`` / ``test_suite_head`` cut them, ``sleep`` slows every
evaluate_gains call down (s) so a test can catch a worker mid-batch."""

from __future__ import annotations

import json
import sys
import time

from morphenv import suites
from morphenv.evaluation import evaluate_gains
from morphenv.tuning.run import tune


def run_worker(spec: dict) -> dict:
    spec = dict(spec)
    pause = spec.pop("sleep", 0.0)
    for key in ("val_suite", "test_suite"):
        head = spec.pop(f"{key}_head", None)
        if head is not None and spec.get(key) is not None:
            spec[key] = suites.get(spec[key]).head(head)

    def slow(*args, **kwargs):
        time.sleep(pause)
        return evaluate_gains(*args, **kwargs)

    return tune(evaluate=slow if pause else evaluate_gains, **spec)


if __name__ == "__main__":
    run_worker(json.loads(sys.argv[1]))
