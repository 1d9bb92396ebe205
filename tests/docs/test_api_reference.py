"""The API reference's plan (docs/_ext/api.py, read without Sphinx): every module but the CLI's
has a page, every public object is documented exactly once, and every other name of it points
to a page that documents it."""
import importlib
import importlib.util
import pkgutil
import sys
from pathlib import Path

import nnbs
import nnbs.codegen
import nnbs.symbolic

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _api():
    spec = importlib.util.spec_from_file_location("nnbs_docs_api", DOCS / "_ext" / "api.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module            # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


API = _api()


def _all_modules() -> set[str]:
    names = set()
    for package in (nnbs, nnbs.symbolic, nnbs.codegen):
        names.add(package.__name__)
        names.update(m.name for m in pkgutil.walk_packages(package.__path__, package.__name__ + "."))
    return {n for n in names if not n.startswith("nnbs.cli")}


def test_every_module_but_the_cli_has_a_page():
    assert set(API.API_MODULES) == _all_modules()
    assert API.API_MODULES[0] == "nnbs" and len(set(API.API_MODULES)) == len(API.API_MODULES)
    # a package's page comes before its modules' pages (a name's home is its shortest path)
    order = {m: i for i, m in enumerate(API.API_MODULES)}
    assert all(order[m.rpartition(".")[0]] < order[m] for m in order if m.count(".") > 1)


def _documented() -> dict[str, object]:
    found = {}
    for module_name, page in API.api_pages().items():
        module = importlib.import_module(module_name)
        for name in page.functions + page.classes + page.exceptions + page.data:
            found[f"{module_name}.{name}"] = getattr(module, name)
    return found


def test_every_public_object_is_documented_exactly_once():
    documented = _documented()
    objects = [o for o in documented.values() if not isinstance(o, (bool, int, float, str, type(None)))]
    assert len({id(o) for o in objects}) == len(objects), "an object documented on two pages"
    pages = API.api_pages()
    for module_name in API.API_MODULES:
        module = importlib.import_module(module_name)
        listed = {name: home for name, home in pages[module_name].reexported}
        for name in module.__all__:
            full = f"{module_name}.{name}"
            assert full in documented or listed.get(name) in documented, f"{full}: documented nowhere"
            if name in listed:
                assert documented[listed[name]] is getattr(module, name) \
                    or documented[listed[name]] == getattr(module, name), f"{full}: another object"


def test_other_names_point_to_documented_objects():
    documented = _documented()
    for page in API.api_pages().values():
        for name, home in page.reexported:
            assert home in documented and home.rpartition(".")[2] == name, (name, home)
    for other, home in API.aliases().items():
        assert home in documented, (other, home)
    # the top level is the public face: nnbs.Problem, not nnbs.problem.Problem
    assert API.aliases()["nnbs.problem.Problem"] == "nnbs.Problem"
    assert documented["nnbs.Problem"] is nnbs.Problem
    # a function named like a module of its package lives on that module's page
    assert documented["nnbs.codegen.generate.generate"] is nnbs.codegen.generate


def test_an_empty_bases_line_is_removed_and_a_real_one_kept():
    from docutils import nodes
    doctree = nodes.document(None, None)
    for text in ("Bases:", "Bases: ValueError", "A plant a scenario can name."):
        doctree += nodes.paragraph(text=text)
    API._no_empty_bases_line(None, doctree)
    assert [p.astext() for p in doctree.findall(nodes.paragraph)] == ["Bases: ValueError", "A plant a scenario can name."]
