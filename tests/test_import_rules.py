"""Import rules between the project's packages, checked statically with `ast`.

The source of every module of `plant_models` and `cdrm_cosim` is parsed (nothing is
imported) and every import -- module level or inside a function, absolute or relative,
even under `if TYPE_CHECKING:` -- is resolved to an edge importer -> imported module.
The rules:

1. `plant_models` imports nothing from `cdrm_cosim`: the plant truth never depends on
   the controller side.
2. `plant_models.fmugen` imports nothing else of `plant_models`: the generator serves any
   family, so it names no family and no shared layer.
3. A family imports no other family (`cdrm_cosim.families.X` may import
   `plant_models.families.X`, its own plant side): families are independent.
4. Generic code (everything outside `*.families.*`, the shared `cable` layers included)
   imports no family module: it reaches families only through the registries
   `plant_models.family` and `cdrm_cosim.family`, which discover them at run time.
5. The module import graph has no cycle.
6. The stages a run passes through import no later stage: `cdrm_cosim.loading` (the
   experiment read and built) imports nothing of `cdrm_cosim.running` (stepping and
   recording it) or `cdrm_cosim.reporting` (drawing and reporting its results), and
   `running` nothing of `reporting`.
"""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("plant_models", "cdrm_cosim")
Edge = tuple[str, str]


def is_module(name: str) -> bool:
    path = ROOT.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def project_module(name: str) -> str | None:
    """The longest prefix of dotted `name` that is a project module (None if not ours)."""
    parts = name.split(".")
    if parts[0] not in PACKAGES:
        return None
    for n in range(len(parts), 0, -1):
        if is_module(".".join(parts[:n])):
            return ".".join(parts[:n])
    return None


def imports_of(module: str, tree: ast.AST, is_package: bool) -> set[Edge]:
    """Edges from `module` (whose parsed source is `tree`) to the project modules it imports."""
    package = module if is_package else module.rpartition(".")[0]
    targets: list[str | None] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets += [project_module(alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                targets.append(project_module(sub if alias.name != "*" and is_module(sub) else base))
    return {(module, target) for target in targets if target}


def project_edges() -> list[Edge]:
    edges: set[Edge] = set()
    for top in PACKAGES:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            is_package = parts[-1] == "__init__"
            module = ".".join(parts[:-1] if is_package else parts)
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            edges |= imports_of(module, tree, is_package)
    return sorted(edges)


def within(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def family_of(name: str) -> str | None:
    """`X` for a module of `plant_models.families.X` or `cdrm_cosim.families.X`, else None."""
    parts = name.split(".")
    return parts[2] if len(parts) >= 3 and parts[0] in PACKAGES and parts[1] == "families" else None


def violations_plant_independent(edges: list[Edge]) -> list[Edge]:
    return [(a, b) for a, b in edges if within(a, "plant_models") and within(b, "cdrm_cosim")]


def violations_generator_standalone(edges: list[Edge]) -> list[Edge]:
    return [(a, b) for a, b in edges if within(a, "plant_models.fmugen")
            and within(b, "plant_models") and not within(b, "plant_models.fmugen")]


def violations_cross_family(edges: list[Edge]) -> list[Edge]:
    return [(a, b) for a, b in edges
            if family_of(a) and family_of(b) and family_of(a) != family_of(b)]


def violations_generic_names_family(edges: list[Edge]) -> list[Edge]:
    return [(a, b) for a, b in edges if family_of(a) is None and family_of(b) is not None]


#: the stages of a run, in the order its data passes through them
STAGES = ("cdrm_cosim.loading", "cdrm_cosim.running", "cdrm_cosim.reporting")


def stage_of(name: str) -> int | None:
    return next((k for k, stage in enumerate(STAGES) if within(name, stage)), None)


def violations_stage_order(edges: list[Edge]) -> list[Edge]:
    return [(a, b) for a, b in edges
            if stage_of(a) is not None and stage_of(b) is not None and stage_of(b) > stage_of(a)]


def cycle(edges: list[Edge]) -> list[str] | None:
    """One import cycle (first module repeated at the end), or None; self-edges are ignored."""
    graph: dict[str, set[str]] = {}
    for a, b in edges:
        graph.setdefault(b, set())
        if a != b:
            graph.setdefault(a, set()).add(b)
    try:
        tuple(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as error:
        return list(reversed(error.args[1]))
    return None


EDGES = project_edges()


def report(rule: str, offending: list[Edge]) -> str:
    return f"{rule}; offending imports:\n" + "\n".join(f"  {a} -> {b}" for a, b in offending)


def test_plant_models_import_nothing_from_cdrm_cosim():
    offending = violations_plant_independent(EDGES)
    assert not offending, report("plant_models must not import cdrm_cosim", offending)


def test_fmu_generator_imports_no_family_and_no_shared_layer():
    offending = violations_generator_standalone(EDGES)
    assert not offending, report("plant_models.fmugen must import only itself", offending)


def test_families_do_not_import_each_other():
    offending = violations_cross_family(EDGES)
    assert not offending, report("a family must not import another family", offending)


def test_generic_code_names_no_family():
    offending = violations_generic_names_family(EDGES)
    assert not offending, report(
        "generic code must reach families only through the registries", offending)


def test_a_stage_of_a_run_imports_no_later_stage():
    offending = violations_stage_order(EDGES)
    assert not offending, report("loading must not import running or reporting, running not reporting", offending)
    assert all(stage_of(module) is not None for module in
               ("cdrm_cosim.loading.experiment", "cdrm_cosim.running.runner", "cdrm_cosim.reporting.report"))


def test_import_graph_has_no_cycle():
    found = cycle(EDGES)
    assert found is None, "import cycle: " + " -> ".join(found or [])


def test_parser_sees_imports():
    assert ("cdrm_cosim.loading.experiment", "cdrm_cosim.loading.plant_groups") in EDGES
    assert len(EDGES) >= 100, f"only {len(EDGES)} import edges found"
    source = ("from . import plant_groups, no_such_name\nfrom ..blocks import base\n"
              "from plant_models.datafiles import checked\nimport numpy, os.path\n"
              "def f():\n    import cdrm_cosim.orchestrator.schedule\n")
    assert imports_of("cdrm_cosim.loading.experiment", ast.parse(source), False) == {
        ("cdrm_cosim.loading.experiment", "cdrm_cosim.loading.plant_groups"),
        ("cdrm_cosim.loading.experiment", "cdrm_cosim.loading"),
        ("cdrm_cosim.loading.experiment", "cdrm_cosim.blocks.base"),
        ("cdrm_cosim.loading.experiment", "plant_models.datafiles"),
        ("cdrm_cosim.loading.experiment", "cdrm_cosim.orchestrator.schedule"),
    }


def test_rules_catch_planted_bugs():
    planted = [
        ("plant_models.export", "cdrm_cosim.running.runner"),                     # rule 1
        ("plant_models.fmugen.csource", "plant_models.datafiles"),        # rule 2
        ("cdrm_cosim.families.a.model", "plant_models.families.b.plant"),  # rule 3
        ("plant_models.cable.winch", "cdrm_cosim.families.a.model"),      # rule 4 (+1)
        ("cdrm_cosim.families.a.model", "plant_models.families.a.plant"),  # allowed
        ("cdrm_cosim.running.runner", "cdrm_cosim.family"),                       # allowed
        ("m.a", "m.b"), ("m.b", "m.c"), ("m.c", "m.a"), ("m.d", "m.d"),   # rule 5
        ("cdrm_cosim.loading.experiment", "cdrm_cosim.running.runner"),  # rule 6
        ("cdrm_cosim.running.runner", "cdrm_cosim.reporting.figures"),   # rule 6
        ("cdrm_cosim.reporting.report", "cdrm_cosim.running.results"),   # allowed: an earlier stage
    ]
    assert violations_plant_independent(planted) == [planted[0], planted[3]]
    assert violations_generator_standalone(planted) == [planted[1]]
    assert violations_cross_family(planted) == [planted[2]]
    assert violations_generic_names_family(planted) == [planted[3]]
    assert violations_stage_order(planted) == [planted[10], planted[11]]
    found = cycle(planted)
    assert found is not None and set(found) == {"m.a", "m.b", "m.c"}
    assert found[0] == found[-1]
    assert cycle(planted[:6] + [("m.d", "m.d")] + planted[10:]) is None
