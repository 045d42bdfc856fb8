"""Sphinx helpers of the frfdd documentation (loaded by ``docs/conf.py``).

* **One entry per object.**  The API pages document every object once, under the path a user
  types (``frfdd.System``, ``frfdd.fe.Material``, ``frfdd.io.resample``).  Docstrings and type
  hints also name the defining module (``frfdd.system.System``) or a bare name in the
  module's namespace (``ModalDamping`` inside :mod:`frfdd.dynamics.synthesis`).  Such a
  reference is resolved by importing it and finding where the *same object* is documented; a
  name that imports to nothing, or to something not documented, stays a nitpicky warning.
* **External names without intersphinx.**  The build runs offline, so intersphinx inventories
  cannot be fetched.  The few external types that frfdd's signatures use (numpy, scipy,
  collections.abc, pathlib, h5py, scikit-learn) link to their pages through the table
  :data:`EXTERNAL`; anything else external stays a warning.
* **Attributes with several names.**  numpydoc's ``a, b`` field under *Attributes* becomes
  one ``:ivar:`` per name (napoleon does this for *Parameters* only, and Sphinx would read
  ``:ivar a, b:`` as a type ``a`` and a name ``b``).
* **Known docstring layouts** (:data:`SECTION_FIXES`): a few docstrings in the package put an
  example or a closing paragraph under their *Parameters* heading, where napoleon reads every
  line as a parameter.  The missing heading is inserted at build time; each entry is a no-op
  once the docstring has its heading.
* Directives ``frfdd-cli`` (the ``--help`` text of a command, from the argparse parser itself)
  and ``frfdd-spec-fields`` (the table of a catalogue specification's keys, from
  :data:`frfdd.catalogue.spec.SPEC_FIELDS`), so the CLI and TOML references cannot drift from
  the code.
"""

from __future__ import annotations

import importlib
import re

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import make_refnode

PY_DOCS = "https://docs.python.org/3/library/"
NUMPY = "https://numpy.org/doc/stable/reference/"
SCIPY = "https://docs.scipy.org/doc/scipy/reference/generated/"

#: External name (as written in a docstring or as a type hint resolves it) → documentation page.
EXTERNAL = {
    "numpy.ndarray": NUMPY + "generated/numpy.ndarray.html",
    "np.ndarray": NUMPY + "generated/numpy.ndarray.html",
    "numpy.random.Generator": NUMPY + "random/generator.html",
    "numpy.random._generator.Generator": NUMPY + "random/generator.html",
    "scipy.sparse.csr_matrix": SCIPY + "scipy.sparse.csr_matrix.html",
    "scipy.sparse._csr.csr_matrix": SCIPY + "scipy.sparse.csr_matrix.html",
    "scipy.signal.csd": SCIPY + "scipy.signal.csd.html",
    "scipy.interpolate.CubicSpline": SCIPY + "scipy.interpolate.CubicSpline.html",
    "scipy.interpolate._cubic.CubicSpline": SCIPY + "scipy.interpolate.CubicSpline.html",
    "scipy.signal.welch": SCIPY + "scipy.signal.welch.html",
    "scipy.signal.get_window": SCIPY + "scipy.signal.get_window.html",
    "collections.abc.Sequence": PY_DOCS + "collections.abc.html#collections.abc.Sequence",
    "collections.abc.Mapping": PY_DOCS + "collections.abc.html#collections.abc.Mapping",
    "collections.abc.Iterable": PY_DOCS + "collections.abc.html#collections.abc.Iterable",
    "collections.abc.Callable": PY_DOCS + "collections.abc.html#collections.abc.Callable",
    "pathlib.Path": PY_DOCS + "pathlib.html#pathlib.Path",
    "Path": PY_DOCS + "pathlib.html#pathlib.Path",
    "h5py.File": "https://docs.h5py.org/en/stable/high/file.html",
    "h5py._hl.files.File": "https://docs.h5py.org/en/stable/high/file.html",
    "h5py.Dataset": "https://docs.h5py.org/en/stable/high/dataset.html",
    "h5py._hl.dataset.Dataset": "https://docs.h5py.org/en/stable/high/dataset.html",
    "sklearn.base.BaseEstimator": "https://scikit-learn.org/stable/modules/generated/sklearn.base.BaseEstimator.html",
    "sklearn.base.ClassifierMixin":
        "https://scikit-learn.org/stable/modules/generated/sklearn.base.ClassifierMixin.html",
    "filelock": "https://py-filelock.readthedocs.io/",
}

#: Object (its ``__module__.__qualname__``) → (first words of the line that starts an
#: unlabelled block, the numpydoc heading it needs).  Remove an entry when the docstring in
#: the package gets its heading (the entry then does nothing anyway).
SECTION_FIXES = {
    "frfdd.dofs.DofIndex": [(">>> idx = DofIndex(", "Examples")],
    "frfdd.fe.properties.Material": [(">>> Material(E=70e9", "Examples")],
    "frfdd.dynamics.damping.ModalDamping": [("Rigid-body modes get no damping", "Notes"),
                                            (">>> ModalDamping(", "Examples")],
    "frfdd.dynamics.damping.modal_damping_matrix": [(">>> import numpy as np", "Examples")],
    "frfdd.updating.trust_region.trust_region_gauss_newton": [("A trust region that collapses", "Notes")],
}

_SECTION_HEADINGS = {"Parameters", "Returns", "Attributes", "Raises", "Notes", "Examples", "Yields",
                     "See Also", "Warns", "Other Parameters", "References"}


def _qualified(obj) -> str:
    return f"{getattr(obj, '__module__', '')}.{getattr(obj, '__qualname__', '')}"


def fix_sections(app, what, name, obj, options, lines) -> None:
    """Insert a missing numpydoc heading before a known unlabelled block (runs before napoleon).

    Also keeps the first line of a data, attribute or property docstring whole: napoleon reads
    ``text: more text`` there as an inline ``type: description``, which frfdd never writes.
    """
    if what in ("data", "attribute", "property") and lines and ":" in lines[0]:
        lines[0:0] = ["..", ""]  # an empty comment: napoleon's "type: description" sees no colon
        return
    fixes = SECTION_FIXES.get(_qualified(obj))
    if not fixes:
        return
    for start, heading in fixes:
        for i, line in enumerate(lines):
            if line.startswith(start):
                previous = [entry.strip() for entry in lines[max(0, i - 3):i] if entry.strip()]
                if heading in previous:
                    break
                lines[i:i] = [heading, "-" * len(heading), ""] if not (i and lines[i - 1].strip()) else \
                    ["", heading, "-" * len(heading), ""]
                break


_IVAR = re.compile(r"^(\s*):ivar ([\w\s,]+?):(.*)$")


def split_ivars(app, what, name, obj, options, lines) -> None:
    """``:ivar a, b: text`` → ``:ivar a: text`` and ``:ivar b: text`` (runs after napoleon)."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        match = _IVAR.match(lines[i])
        names = [n.strip() for n in match.group(2).split(",")] if match else []
        if len(names) < 2:
            out.append(lines[i])
            i += 1
            continue
        indent, text = match.group(1), match.group(3)
        body = [text]
        i += 1
        while i < len(lines) and lines[i].startswith(indent + " ") and not _IVAR.match(lines[i]) \
                and not lines[i].lstrip().startswith(":"):
            body.append(lines[i])
            i += 1
        for n in names:
            out.append(f"{indent}:ivar {n}:{body[0]}")
            out.extend(body[1:])
    lines[:] = out


def public_bases(app, name, obj, options, bases) -> None:
    """Leave private base classes (``_Base``) out of "Bases:"; they are not documented."""
    bases[:] = [b for b in bases if not getattr(b, "__name__", "").startswith("_")]


# ----------------------------------------------------------------- references
def _import(path: str):
    """The object a dotted path names, or None: attributes first (``frfdd.dynamics.modes`` is
    the function the package exports), then the longest importable module."""
    parts = path.split(".")
    try:
        obj = importlib.import_module(parts[0])
        for k, attr in enumerate(parts[1:], start=1):
            if hasattr(obj, attr):
                obj = getattr(obj, attr)
            else:
                obj = importlib.import_module(".".join(parts[:k + 1]))
        return obj
    except Exception:  # noqa: BLE001 - fall back to the longest module prefix
        pass
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except Exception:  # noqa: BLE001 - a path that does not import names nothing
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _key(obj):
    target = getattr(obj, "fget", obj)  # a property by its getter
    return id(target)


def _documented(env) -> dict[int, str]:
    """id of every documented frfdd object → the name it is documented under."""
    cache = getattr(env, "_frfdd_documented", None)
    if cache is not None and cache[0] == len(env.get_domain("py").objects):
        return cache[1]
    table: dict[int, str] = {}
    for name, entry in sorted(env.get_domain("py").objects.items()):
        if not name.startswith("frfdd") or getattr(entry, "aliased", False):
            continue
        obj = _import(name)
        if obj is not None and not isinstance(obj, (int, float, str, bool, tuple)):
            table.setdefault(_key(obj), name)
    env._frfdd_documented = (len(env.get_domain("py").objects), table)
    return table


def resolve_reference(app, env, node, contnode):
    """A missing Python reference: an alias of a documented frfdd object, or an external name."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    if target in EXTERNAL:
        reference = nodes.reference("", "", internal=False, refuri=EXTERNAL[target], reftitle=target)
        reference.append(contnode)
        return reference
    candidates = [target]
    if not target.startswith("frfdd"):
        # a bare name: look in the namespaces of the object whose docstring holds it
        contexts = []
        source = str(node.source or "")
        if ":docstring of " in source:
            contexts.append(source.rsplit(":docstring of ", 1)[1])
        module, cls = node.get("py:module"), node.get("py:class")
        if module:
            owner = _import(f"{module}.{cls}") if cls else None
            if owner is not None and getattr(owner, "__module__", None):
                contexts.append(f"{owner.__module__}.{owner.__qualname__}")
            contexts.append(f"{module}.{cls}" if cls else module)
        for context in contexts:
            parts = context.split(".")
            candidates += [".".join(parts[:cut] + [target]) for cut in range(len(parts), 0, -1)]
    objects = env.get_domain("py").objects
    for candidate in candidates:
        if not candidate.startswith("frfdd"):
            continue
        if candidate in objects:  # documented under this very path (data constants, say)
            entry = objects[candidate]
            return make_refnode(app.builder, node.get("refdoc", ""), entry.docname, entry.node_id, contnode,
                                candidate)
        obj = _import(candidate)
        if obj is None or isinstance(obj, (int, float, str, bool)):
            continue
        name = _documented(env).get(_key(obj))
        if name is None:
            continue
        entry = objects[name]
        return make_refnode(app.builder, node.get("refdoc", ""), entry.docname, entry.node_id, contnode, name)
    if "." not in target:  # a bare name documented exactly once (type hints such as ``DofLike``)
        found = [n for n, e in objects.items() if n.startswith("frfdd.") and n.rsplit(".", 1)[1] == target
                 and not getattr(e, "aliased", False)]
        if len(found) == 1:
            entry = objects[found[0]]
            return make_refnode(app.builder, node.get("refdoc", ""), entry.docname, entry.node_id, contnode,
                                found[0])
    return None


# ----------------------------------------------------------------- directives
class CliHelp(SphinxDirective):
    """``.. frfdd-cli:: study fte`` — the ``--help`` text of that command, from its parser."""

    required_arguments = 0
    optional_arguments = 3

    def run(self):
        from frfdd.cli import _build_parser

        parser = _build_parser()
        for word in self.arguments:
            actions = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
            parser = actions[0].choices[word]
        text = parser.format_help()
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


class SpecFields(SphinxDirective):
    """``.. frfdd-spec-fields::`` — one table row per key of a catalogue specification."""

    option_spec = {"section": directives.unchanged}

    def run(self):
        from frfdd.catalogue.spec import STRUCTURES, structure_fields
        from frfdd.catalogue.spec_fields import SpecValueError, toml_text

        rows, seen = [], set()
        for structure in STRUCTURES:  # the shared sections once, then each structure's own
            for section, fields in structure_fields(structure).items():
                if section in seen:
                    continue
                seen.add(section)
                where = f"[{section}]" if len(seen) <= 3 else f"[{section}] ({structure})"
                for key, field in fields.items():
                    try:
                        field.check(None)
                        rule = ""
                    except SpecValueError as error:
                        rule = re.sub(r",? not a NoneType$", "", str(error))
                    default = "(required)" if field.required else \
                        ("—" if field.default is None else toml_text(list(field.default) if isinstance(field.default, tuple) else field.default))
                    rows.append((where, key, default, rule))
        table = nodes.table()
        group = nodes.tgroup(cols=4)
        table += group
        for width in (12, 14, 14, 60):
            group += nodes.colspec(colwidth=width)
        head = nodes.thead()
        group += head
        body = nodes.tbody()
        group += body
        for target, cells in ((head, ("section", "key", "default", "valid values")),) + tuple((body, r) for r in rows):
            row = nodes.row()
            for k, cell in enumerate(cells):
                entry = nodes.entry()
                entry += nodes.paragraph("", "", nodes.literal(cell, cell) if k < 3 and cell not in ("—",) else
                                         nodes.Text(cell))
                row += entry
            target += row
        return [table]


def setup(app):
    app.connect("autodoc-process-docstring", fix_sections, priority=100)
    app.connect("autodoc-process-docstring", split_ivars, priority=900)
    app.connect("autodoc-process-bases", public_bases)
    app.connect("missing-reference", resolve_reference)
    app.add_directive("frfdd-cli", CliHelp)
    app.add_directive("frfdd-spec-fields", SpecFields)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
