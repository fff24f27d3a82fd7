"""Sphinx configuration of the user documentation (``make docs`` -> docs/_build/html).

MyST Markdown pages, the furo theme, and the library's API from its docstrings: autosummary
recurses from the top package, so a module added or moved is documented without a list here.
The build imports every module, including the nodes (rclpy, cdpr_reconfig_interfaces): it runs
with the venv's python after ``source tools/ros_env.sh``.
"""

from __future__ import annotations

import ast
import builtins
import dataclasses
import importlib
import importlib.util
import io
import pkgutil
import re
import tokenize
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

from sphinx import addnodes
from sphinx.ext import autosummary
from sphinx.pycode import ModuleAnalyzer

import cdpr_reconfig_ros

PACKAGE = cdpr_reconfig_ros.__name__

project = PACKAGE
author = f"{PACKAGE} maintainers"
copyright = author
release = cdpr_reconfig_ros.__version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.autosummary"]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}  # .rst: the API pages autosummary writes
root_doc = "index"
exclude_patterns = ["_build"]
# The build downloads nothing (no intersphinx: CI and the developers reach no documentation
# server), and the pages link only to the site's own files and public URLs.

# ---------------------------------------------------------------- MyST
myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
myst_heading_anchors = 3  # [text](page.md#a-heading) links to headings, as on GitHub

# ---------------------------------------------------------------- API from the docstrings
autosummary_generate = True
autosummary_imported_members = False
STUBS = Path(__file__).resolve().parent / "_api"  # the module pages autosummary writes (api.md's :toctree:)
# python -m cdpr_reconfig_ros.cli would run the command line when autosummary imports it
autosummary_mock_imports = [f"{PACKAGE}.cli.__main__"]
# undoc-members: every name autosummary lists has its entry; ignore-module-all: a package that
# re-exports a submodule's function (cli.main) is not documented as its second home
autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_inherit_docstrings = False  # rclpy's Node docstrings are not this package's

# Nitpicky (-n): every cross-reference must resolve. Other libraries' types (in signatures) have
# nothing to link to offline, so those alone are let through.
nitpicky = True
_ELSEWHERE = (
    "numpy np scipy trimesh rtree yaml mcap mcap_ros2 matplotlib tqdm foxglove websockets "
    "rclpy rosidl_runtime_py builtin_interfaces geometry_msgs std_msgs std_srvs sensor_msgs "
    "visualization_msgs action_msgs rcl_interfaces unique_identifier_msgs cdpr_reconfig_interfaces "
    "pathlib argparse subprocess threading collections ctypes typing types enum io os queue "
    "concurrent asyncio socket logging datetime dataclasses"
).split()
nitpick_ignore_regex = [(r"py:.*", rf"({'|'.join(_ELSEWHERE)})\..*")]

# ---------------------------------------------------------------- HTML
highlight_language = "none"  # a literal block in a docstring is a formula; code blocks name their language
html_theme = "furo"
html_title = PACKAGE
html_show_sourcelink = False  # the Markdown sources are in the repository
html_copy_source = False

# ---------------------------------------------------------------- docstrings as written
# The docstrings are prose for people reading the code. Cross-references are written as Python
# resolves names in the module (``:mod:`..names```, relative-import style, or a name the module
# imports or the class defines), |x| is a norm rather than a reST substitution, and a constant is
# explained by the comment on its line. Those are translated for Sphinx here, so the docstrings
# stay as they are and nitpicky mode still checks every reference.

ROLE = re.compile(r"(:(?:py:)?(?:mod|func|class|meth|attr|data|obj|exc|const)):`([^`<>]+)`")
LITERAL = re.compile(r"(``.+?``|:[a-z:]+:`[^`]*`)")  # inline literals and roles keep their pipes
CONSTANT = re.compile(r"[A-Z][A-Z0-9_]*")


@cache
def _modules() -> tuple[str, ...]:
    """Every module of the package, by its full name."""
    walk = pkgutil.walk_packages(cdpr_reconfig_ros.__path__, PACKAGE + ".", onerror=lambda name: None)
    return (PACKAGE, *(m.name for m in walk if not m.name.endswith(".__main__")))


def _lookup(dotted: str) -> Any:
    """The object that a full dotted name of the package names, or None."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        name = ".".join(parts[:cut])
        if name not in _modules():
            continue
        try:
            obj: Any = importlib.import_module(name)
        except Exception:  # a module that does not import: autodoc reports it, no link here
            return None
        for attr in parts[cut:]:
            obj = getattr(obj, attr, None)
            if obj is None:
                return None
        return obj
    return None


def _canonical(dotted: str) -> str | None:
    """Where the named object is documented: a module or what the package defines, by its own
    module's name; a constant where it was found; None for nothing or for another library's."""
    obj = _lookup(dotted)
    if obj is None:
        return None
    if isinstance(obj, ModuleType):
        return obj.__name__
    if isinstance(obj, property):
        obj = obj.fget
    if isinstance(obj, type) or callable(obj):
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if isinstance(module, str) and isinstance(qualname, str) and module.startswith(PACKAGE):
            return f"{module}.{qualname}"
        return None
    return dotted


def _resolve(target: str, scopes: list[str], package: str) -> str | None:
    """The full name of ``target`` as written in a docstring, or None (left to Sphinx as it is)."""
    if target.startswith("."):  # relative-import style: Python's rule, then a unique module suffix
        try:
            found = _canonical(importlib.util.resolve_name(target, package))
        except ImportError:
            found = None
        if found:
            return found
        head, _, rest = target.lstrip(".").partition(".")
        hits = {_canonical(m + "." + rest if rest else m) for m in _modules() if m.endswith("." + head)} - {None}
        return hits.pop() if len(hits) == 1 else None
    for scope in scopes:  # the object itself (a class), its class, its module, its package
        found = _canonical(f"{scope}.{target}")
        if found:
            return found
    return None


def _link(role: str, written: str, scopes: list[str], package: str) -> str:
    """One role as Sphinx reads it: the canonical target, the title as written (a private name,
    which has no entry, as a literal)."""
    short = written.lstrip("~")
    full = _resolve(short, scopes, package)
    title = short.lstrip(".").rpartition(".")[2] if written.startswith("~") else short.lstrip(".")
    if full is None:
        return f"{role}:`{written}`"
    if any(part.startswith("_") and not part.startswith("__") for part in full.split(".")):
        return f"``{title}``"
    return f"{role}:`{title} <{full}>`"


def _escape_pipes(line: str) -> str:
    """``|`` outside inline literals and roles as a character (``|a - b|`` is a norm)."""
    parts = LITERAL.split(line)
    return "".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def _constants(module: ModuleType) -> dict[str, tuple[str, list[str]]]:
    """The module's own constants (NAME = value): the value as written, and its ``#:`` comment
    or else the comment on its line."""
    try:
        analyzer = ModuleAnalyzer.for_module(module.__name__)
    except Exception:  # no source (an extension module)
        return {}
    documented = {name: list(doc) for (scope, name), doc in analyzer.find_attr_docs().items() if not scope}
    comments = {
        tok.start[0]: tok.string.lstrip("#").strip()
        for tok in tokenize.generate_tokens(io.StringIO(analyzer.code).readline)
        if tok.type == tokenize.COMMENT
    }
    found: dict[str, tuple[str, list[str]]] = {}
    for node in ast.parse(analyzer.code).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target: ast.expr = node.targets[0]
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            target = node.target
        else:
            continue
        if isinstance(target, ast.Name) and node.value is not None and CONSTANT.fullmatch(target.id):
            value = ast.get_source_segment(analyzer.code, node.value) or ""
            comment = comments.get(node.end_lineno or node.lineno)
            found[target.id] = (value, documented.get(target.id) or ([comment] if comment else []))
    return found


def _constant_entries(module: ModuleType, translate: Any) -> list[str]:
    """reST for the module's constants: shown as written in the source (``Path(__file__)...``, not
    the path it has on the machine that built the site)."""
    entries: list[str] = []
    for name, (value, doc) in _constants(module).items():
        entries += ["", f".. py:data:: {name}"]
        if "\n" not in value and len(value) <= 60:
            entries.append(f"   :value: {value}")
        entries += ["", *(f"   {line}" for line in translate(doc))] if doc else []
    return ["", ".. rubric:: Constants", *entries] if entries else []


def _skip_constants(app: Any, what: str, name: str, obj: Any, skip: bool, options: Any) -> bool | None:
    """A module's constants are written by :func:`_constant_entries`, not by autodoc (whose value
    would be the object's repr)."""
    is_value = not (isinstance(obj, type | ModuleType) or callable(obj))
    return True if what == "module" and CONSTANT.fullmatch(name) and is_value else None


def _process_docstring(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    if what == "module":
        module, package = name, name if hasattr(obj, "__path__") else name.rpartition(".")[0]
    else:
        module = getattr(obj, "__module__", None) or name.rpartition(".")[0]
        package = module.rpartition(".")[0]
    parts = name.split(".")
    scopes = [".".join(parts[:n]) for n in range(len(parts), len(module.split(".")) - 1, -1)]
    if what not in ("module", "class", "exception"):
        scopes = scopes[1:]  # a function's or attribute's own name is no namespace
    scopes.append(package)  # a sibling module named without the dot (search.Planner in planning/)

    def translate(text: list[str]) -> list[str]:
        out, literal_indent = list(text), None
        for i, line in enumerate(out):
            indent = len(line) - len(line.lstrip())
            if literal_indent is not None and line.strip() and indent <= literal_indent:
                literal_indent = None
            if literal_indent is None:
                out[i] = ROLE.sub(lambda m: _link(m.group(1), m.group(2).strip(), scopes, package), _escape_pipes(line))
                if line.rstrip().endswith("::"):
                    literal_indent = indent
        return out

    lines[:] = translate(lines)
    if what == "module":
        lines.extend(_constant_entries(obj, translate))


def _builtins_exactly(app: Any, doctree: Any) -> None:
    """A builtin in a signature (``kind: type``) names the builtin: Sphinx would search it like
    ``.type`` among the package's attributes (TopicInfo.type, ...) and find several."""
    for node in doctree.findall(addnodes.pending_xref):
        if node.get("refdomain") == "py" and node.get("refspecific") is False and hasattr(builtins, node["reftarget"]):
            del node["refspecific"]


def _factory_defaults(app: Any, what: str, name: str, obj: Any, options: Any, signature: str | None, annotation: Any):
    """A dataclass field's default_factory as a call (``dict()``): the ``<factory>`` that Python
    writes is no expression, and Sphinx would split the signature at every comma."""
    if signature is None or "<factory>" not in signature or not dataclasses.is_dataclass(obj):
        return None
    for field in dataclasses.fields(obj):
        if field.init and field.default_factory is not dataclasses.MISSING:
            made = getattr(field.default_factory, "__qualname__", "")
            signature = signature.replace("<factory>", f"{made}()" if made.isidentifier() else "...", 1)
    return signature, annotation


def _names_where_written(app: Any, env: Any, node: Any, contnode: Any) -> Any:
    """A name that Sphinx did not find (an annotation left as written, ``msg: WinchStates``) looked
    up in the module that wrote it: the package's own object links to its entry, another
    library's type stays plain text, anything else is reported."""
    module, target = node.get("py:module"), node.get("reftarget", "")
    if node.get("refdomain") != "py" or not module or target.startswith("."):
        return None
    full = _resolve(target, [module], module.rpartition(".")[0])
    if full and full != target:
        domain = env.get_domain("py")
        return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], full, node, contnode)
    obj = _lookup(f"{module}.{target}")
    owner = getattr(obj, "__module__", None) if obj is not None else None
    return contnode if isinstance(owner, str) and owner.split(".")[0] in _ELSEWHERE else None


def _modules_first(name: str, grouped_exception: bool = True) -> tuple[Any, Any, str]:
    """A module of the package by its name, even where its package re-exports a function of the
    same name (``cli.main``, for the console script): autosummary would document the function in
    the module's place and the module nowhere."""
    if name in _modules():
        return importlib.import_module(name), None, name
    return _import_by_name(name, grouped_exception)


_import_by_name = autosummary._import_by_name  # the pinned Sphinx's (constraints.txt)
autosummary._import_by_name = _modules_first


def _drop_stale_stubs(app: Any) -> None:
    """A module moved or removed leaves no page behind: its stub would no longer import."""
    for stub in STUBS.glob("*.rst"):
        if stub.stem not in _modules():
            stub.unlink(missing_ok=True)


def setup(app: Any) -> None:
    app.connect("builder-inited", _drop_stale_stubs, priority=400)  # before autosummary writes
    app.connect("autodoc-process-docstring", _process_docstring)
    app.connect("autodoc-skip-member", _skip_constants)
    app.connect("autodoc-process-signature", _factory_defaults)
    app.connect("doctree-read", _builtins_exactly)
    app.connect("missing-reference", _names_where_written)
