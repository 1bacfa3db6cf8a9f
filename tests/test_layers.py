"""The package's layers (ARCHITECTURE.md draws them): a module imports only from its own layer
or the layers below, with every import counted, those inside functions too, and no two units
import each other, directly or round a circle. A unit is a top-level module or package of
``morphenv`` (``morphenv.policies`` with everything in it); ``morphenv._core``, the extension,
lies under them all."""

import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "morphenv"

#: Bottom to top. What each layer is for is in ARCHITECTURE.md.
LAYERS = [
    (
        "foundation",
        {
            "errors",
            "_checks",
            "_files",
            "_provenance",
            "algorithms",
            "trajectory",
            "schema",
            "rendering",
            "statistics",
            "confidence",
            "control",
            "backends",
            "conditions",
        },
    ),
    ("model", {"gains", "vehicle", "simulation", "paper", "plots", "suites", "evaluation"}),
    ("envs", {"envs", "vector", "sb3", "baselines", "rllib", "privileged"}),
    ("policies", {"policies", "hyperparams"}),
    ("flying and scoring", {"rollout", "scoring", "report", "robustness", "constant_action", "tuning"}),
    ("training", {"train", "sbx_ppo", "benchmark", "rl_study"}),
    ("front doors", {"cli", "__main__", "evaluate", ""}),  # "": the package itself, the public API
]
#: Imports of the package itself from below, each with its reason.
ALLOWED_UP = {
    ("rllib", ""): "an env-runner process imports morphenv to register the gym ids before it makes an env",
}


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _edges() -> set[tuple[str, str, str]]:
    """``(importing unit, imported unit, importing module)`` for every import between two units."""
    modules = _modules()
    edges = set()
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
                subs = [f"{base}.{a.name}" for a in node.names]
                known = [t for t in subs if t in modules or t == "morphenv._core"]
                targets = known if len(known) == len(subs) else [base, *known]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            for target in targets:
                if not (target == "morphenv" or target.startswith("morphenv.")) or target == "morphenv._core":
                    continue
                while target not in modules and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target in modules and _unit(target) != _unit(name):
                    edges.add((_unit(name), _unit(target), name))
    return edges


def test_every_unit_has_a_layer():
    layered = set().union(*(units for _, units in LAYERS))
    units = {_unit(m) for m in _modules()}
    assert units == layered, f"not in a layer: {sorted(units - layered)}; gone: {sorted(layered - units)}"


def test_no_module_imports_from_a_layer_above_its_own():
    level = {u: i for i, (_, units) in enumerate(LAYERS) for u in units}
    upward = sorted(
        f"{module} imports morphenv.{dst or '(the package)'}: layer {LAYERS[level[src]][0]!r} below {LAYERS[level[dst]][0]!r}"
        for src, dst, module in _edges()
        if level[dst] > level[src] and (src, dst) not in ALLOWED_UP
    )
    assert not upward, "\n".join(upward)


def test_no_two_units_import_each_other_even_round_a_circle():
    graph: dict[str, set[str]] = {}
    for src, dst, _ in _edges():
        if (src, dst) not in ALLOWED_UP:
            graph.setdefault(src, set()).add(dst)

    def reaches(a: str, b: str) -> bool:
        seen, todo = set(), [a]
        while todo:
            for nxt in graph.get(todo.pop(), ()):
                if nxt == b:
                    return True
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return False

    circles = sorted((a, b) for a, targets in graph.items() for b in targets if reaches(b, a))
    assert not circles, circles
