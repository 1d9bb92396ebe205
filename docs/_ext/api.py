"""The API reference: every module of nnbs, each public name documented once.

The reference starts from the roots listed in ``docs/api/index.md`` (``nnbs``,
``nnbs.symbolic``, ``nnbs.codegen``); every package page lists its submodules, so every module
but the CLI's (documented on the command-line page) has a page. :data:`API_MODULES` is that
order: a package before its submodules. Each public name (from the module's ``__all__``) is
documented on the page of the first module of that order that exports it; later modules list it
as re-exported, linking there. Any other import path of a documented object (the module that
defines it, a package that re-exports it) resolves to that page through Sphinx's
``missing-reference`` event, so a docstring may name an object by any path it is imported by.
"""
from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from docutils import nodes

__all__ = ["INDEX", "EXCLUDED", "ROOTS", "API_MODULES", "ApiPage", "api_pages", "aliases",
           "nnbs_version", "setup"]

#: The API reference's index page; its autosummary list with a toctree is :data:`ROOTS`.
INDEX = Path(__file__).resolve().parents[1] / "api" / "index.md"
#: Modules left out of the API reference, with their submodules: the CLI has its own page.
EXCLUDED = ("nnbs.cli",)


def _listed_roots(index: Path) -> tuple[str, ...]:
    """The module names of the autosummary list with a ``:toctree:`` of ``index``, in order."""
    block = re.search(r"\.\. autosummary::\n(?:   :.*\n)*?   :toctree:.*\n(?:   :.*\n)*\n((?:   \S+\n)+)",
                      index.read_text())
    if block is None:
        raise RuntimeError(f"{index}: no autosummary list with a toctree")
    return tuple(line.strip() for line in block.group(1).splitlines())


def _documented(name: str) -> bool:
    return not any(name == e or name.startswith(e + ".") for e in EXCLUDED) \
        and not name.endswith(".__main__")


def _walk(root: str) -> list[str]:
    """``root`` and its modules, each package before its submodules."""
    module = importlib.import_module(root)
    names = [root]
    if hasattr(module, "__path__"):
        names += [m.name for m in pkgutil.walk_packages(module.__path__, root + ".")]
    return [n for n in names if _documented(n)]


#: The API reference's index roots (``nnbs`` first).
ROOTS = _listed_roots(INDEX)
#: Every documented module, in page order: each root and its modules, a package before its
#: submodules, a root's own subpackages skipped when listed as a root of their own.
API_MODULES = tuple(dict.fromkeys(m for root in ROOTS for m in _walk(root)))


@dataclass
class ApiPage:
    """What one module's page documents.

    Parameters
    ----------
    functions, classes, exceptions, data : list of str
        Names first exported by this module, documented here.
    reexported : list of tuple of (str, str)
        ``(name, full name of its home)`` for the names documented on an earlier page.
    modules : list of str
        Names of the package's direct submodules, relative to it (empty for a module).
    own_pages : bool
        Each name on a page of its own (the first root, ``nnbs``: the public face), instead of
        all on the module's page.
    """

    functions: list[str] = field(default_factory=list)
    classes: list[str] = field(default_factory=list)
    exceptions: list[str] = field(default_factory=list)
    data: list[str] = field(default_factory=list)
    reexported: list[tuple[str, str]] = field(default_factory=list)
    modules: list[str] = field(default_factory=list)
    own_pages: bool = False


def _identity(name: str, obj: Any) -> Any:
    """What makes two exports the same object: the object itself, except for plain values
    (numbers, strings: Python shares small ones), which are the same under the same name."""
    if obj is None or isinstance(obj, (bool, int, float, str, bytes)):
        return (name, type(obj).__name__, obj)
    return id(obj)


def _kind(obj: Any) -> str:
    if inspect.isclass(obj):
        return "exceptions" if issubclass(obj, BaseException) else "classes"
    if inspect.isfunction(obj) or inspect.isbuiltin(obj):
        return "functions"
    return "data"


def _build() -> tuple[dict[str, ApiPage], dict[str, str], dict[int, str]]:
    pages: dict[str, ApiPage] = {}
    home: dict[Any, str] = {}
    alias: dict[str, str] = {}
    for module_name in API_MODULES:
        module = importlib.import_module(module_name)
        home[id(module)] = module_name
        page = pages[module_name] = ApiPage(own_pages=module_name == ROOTS[0])
        if hasattr(module, "__path__"):
            page.modules = [m.name for m in pkgutil.iter_modules(module.__path__)
                            if _documented(f"{module_name}.{m.name}")]
        for name in module.__all__:
            obj = getattr(module, name)
            key = _identity(name, obj)
            full = f"{module_name}.{name}"
            if name in page.modules:
                # a package exporting a function named like one of its modules (nnbs.codegen's
                # generate): one name cannot be both, so the function lives on the module's page
                page.reexported.append((name, f"{full}.{name}"))
                alias[full] = f"{full}.{name}"
                continue
            if key in home:
                page.reexported.append((name, home[key]))
                alias[full] = home[key]
                continue
            home[key] = full
            getattr(page, _kind(obj)).append(name)
            defined = getattr(obj, "__module__", None)
            qualname = getattr(obj, "__qualname__", None)
            if isinstance(defined, str) and isinstance(qualname, str) and f"{defined}.{qualname}" != full:
                alias[f"{defined}.{qualname}"] = full
    by_id = {key: name for key, name in home.items() if isinstance(key, int)}
    return pages, alias, by_id


_PAGES, _ALIASES, _HOMES = _build()


def api_pages() -> dict[str, ApiPage]:
    """Module name -> its :class:`ApiPage` (the ``api`` variable of the autosummary templates).

    Returns
    -------
    dict of str to ApiPage
    """
    return _PAGES


def aliases() -> dict[str, str]:
    """Every other full name of a documented object -> the full name it is documented under.

    Returns
    -------
    dict of str to str
    """
    return _ALIASES


def nnbs_version() -> str:
    """The installed nnbs version (the site's release).

    Returns
    -------
    str
    """
    from importlib.metadata import version
    return version("nnbs")


def _home_of_alias(target: str) -> str | None:
    """``target`` with its longest aliased prefix replaced by that prefix's home."""
    parts = target.split(".")
    for i in range(len(parts), 0, -1):
        prefix = ".".join(parts[:i])
        if prefix in _ALIASES:
            return ".".join([_ALIASES[prefix]] + parts[i:])
    return None


def _home_in_scope(target: str, described: str) -> str | None:
    """``target`` as Python reads it where the object ``described`` (a dotted path) is defined:
    a name of its class or of its module's namespace, mapped to the name that object is
    documented under."""
    parts = described.split(".")
    for i in range(len(parts), 0, -1):
        if ".".join(parts[:i]) in sys.modules:
            break
    else:
        return None
    scopes = [sys.modules[".".join(parts[:i])]]
    for name in parts[i:]:
        inner = getattr(scopes[-1], name, None)
        if inner is None:
            break
        scopes.append(inner)
    defined = next((o.__module__ for o in reversed(scopes[1:])
                    if isinstance(getattr(o, "__module__", None), str)), None)
    if defined in sys.modules:
        scopes.insert(1, sys.modules[defined])
    first, _, rest = target.partition(".")
    for scope in reversed(scopes):
        if inspect.isclass(scope) and id(scope) in _HOMES \
                and (first in vars(scope) or first in vars(scope).get("__annotations__", {})):
            return f"{_HOMES[id(scope)]}.{target}"
        if not inspect.ismodule(scope) or not hasattr(scope, first):
            continue
        obj = getattr(scope, first)
        if id(obj) in _HOMES:
            return _HOMES[id(obj)] + (f".{rest}" if rest else "")
        if first in getattr(scope, "__all__", ()) and scope.__name__ in _PAGES:
            full = f"{scope.__name__}.{target}"        # a plain value, documented where exported
            return _home_of_alias(full) or full
    return None


def _described(node) -> list[str]:
    """Dotted paths of the object whose docstring holds ``node``: named in the node's source
    (``...: docstring of nnbs.scenarios.schema.load_scenario``), or, in an autosummary table
    (which shows the first sentence of each item's docstring), the item named in the row's first
    cell, relative to the page's module or absolute."""
    from docutils import nodes

    source = node.source or (node.parent.source if node.parent is not None else None) or ""
    if "docstring of " in source:
        return [source.rpartition("docstring of ")[2].strip()]
    row = node.parent
    while row is not None and not isinstance(row, nodes.row):
        row = row.parent
    if row is None or not row.children:
        return []
    item = row.children[0].astext().strip().removesuffix("()")
    context = node.get("py:module")
    return ([f"{context}.{item}"] if context else []) + [item]


def _resolve(app, env, node, contnode):
    """``missing-reference``: a Python reference by another import path of a documented object
    (the module defining it, a package re-exporting it, or a short name in the namespace of the
    docstring it is in) is resolved to its home."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip(".~")
    context = node.get("py:module")
    homes = [_home_of_alias(target), _home_of_alias(f"{context}.{target}") if context else None]
    homes += [_home_in_scope(target, described) for described in _described(node)]
    domain = env.get_domain("py")
    for home in filter(None, homes):
        found = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], home, node,
                                    contnode)
        if found is not None:
            return found
    return None


def _dataclass_defaults(app, what, name, obj, options, signature, return_annotation):
    """``autodoc-process-signature``: a dataclass field's ``default_factory`` shows as
    ``<factory>``, which is no Python expression (Sphinx would then split the signature at every
    comma); it is shown as ``...``."""
    if signature and "<factory>" in signature:
        return signature.replace("<factory>", "..."), return_annotation
    return None


def _no_object_base(app, name, obj, options, bases):
    """``autodoc-process-bases``: ``object`` is not listed as a class's base."""
    bases[:] = [b for b in bases if b is not object]


def _no_empty_bases_line(app, doctree):
    """``doctree-read``: autodoc writes a "Bases:" line under every class, also when
    :func:`_no_object_base` left it no base; that empty line is removed."""
    for paragraph in list(doctree.findall(nodes.paragraph)):
        if paragraph.astext().strip() == "Bases:":
            paragraph.parent.remove(paragraph)


def setup(app):
    """Sphinx extension entry point: the reference resolution and the signature fixes above."""
    app.connect("missing-reference", _resolve)
    app.connect("autodoc-process-signature", _dataclass_defaults)
    app.connect("autodoc-process-bases", _no_object_base)
    app.connect("doctree-read", _no_empty_bases_line)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
