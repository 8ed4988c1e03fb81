"""Sphinx configuration of the API reference and the guides.

Build (from the repository's root)::

    pip install -c constraints.txt -e ".[docs]"
    python -m sphinx -W -b html docs docs/_build/html

The guides are the Markdown files of this folder, read as they are by MyST; the API pages
(``api/*.rst``) are made by autodoc from the docstrings. Nothing is fetched at build time.
"""

from __future__ import annotations

import posixpath
from pathlib import Path

from docutils import nodes
from sphinx import addnodes
from sphinx.ext import viewcode

import sb3_ad3

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent

project = "sb3-ad3"
author = "sb3-ad3 contributors"
copyright = "sb3-ad3 contributors"
version = release = sb3_ad3.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.viewcode",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# only .rst and .md are sources; render_envs.py and the pictures are not
exclude_patterns = ["_build", "**/.ipynb_checkpoints"]

# --- autodoc -----------------------------------------------------------------------------------------
autodoc_member_order = "bysource"
autodoc_class_signature = "mixed"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
# the constructor's parameters are in the class docstring, as in Stable-Baselines3
autoclass_content = "class"

# --- MyST: the Markdown guides as they are ---------------------------------------------------------
# GitHub's heading anchors (the guides link to ``file.md#heading-slug``)
myst_heading_anchors = 6

# --- HTML ------------------------------------------------------------------------------------------
html_theme = "sphinx_rtd_theme"
html_title = f"sb3-ad3 {release}"
html_show_sourcelink = False
html_copy_source = False

# The Markdown files link to each other by their paths in the repository, as on GitHub. Links to the
# two included files (README.md, benchmarks/README.md) go to their pages; links to the repository's
# other files outside docs/ (the benchmarks' reports and figures) go to those files in the repository.
repository_url = "https://github.com/sb3-ad3/sb3-ad3/blob/main/"
# repository file -> the page of docs/ that includes it
included_pages = {"README.md": "readme", "benchmarks/README.md": "benchmarks"}


def _repository_file(app, node: nodes.Element) -> tuple[str, str | None] | None:
    """(path in the repository, anchor) of a MyST link to a file of the repository that is no page of
    the docs, or None."""
    srcdir = Path(app.srcdir)
    if isinstance(node, addnodes.download_reference):
        path, anchor = Path(app.env.relfn2path(node["reftarget"], app.env.docname)[1]), None
    elif node.get("refdomain") == "doc":
        if node["reftarget"] in app.env.found_docs:
            return None
        # a Markdown file outside docs/: Sphinx names it by its absolute path, less the suffix
        path, anchor = srcdir / f"{node['reftarget']}.md", node.get("reftargetid")
    elif node.get("refdomain") is None and node.source:
        # not found from the including page: relative to the file the link is written in (an included one)
        target, _, anchor = node["reftarget"].partition("#")
        if not target or "://" in target:
            return None
        path, anchor = Path(node.source).parent / target, anchor or None
    else:
        return None
    try:
        relative = path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return None
    return (relative, anchor) if (ROOT / relative).exists() else None


def _repository_links(app, doctree: nodes.document) -> None:
    """Point the MyST links to files of the repository that are no pages at their pages (included
    files, the guides from an included file) or at the files in the repository."""
    links = doctree.findall(
        lambda node: (
            isinstance(node, addnodes.pending_xref | addnodes.download_reference) and node.get("reftype") == "myst"
        )
    )
    for node in list(links):
        found = _repository_file(app, node)
        if found is None:
            continue
        relative, anchor = found
        docname = included_pages.get(relative)
        if docname is None and relative.startswith("docs/"):
            docname = app.env.path2doc(str(ROOT / relative))
            if docname is None and isinstance(node, addnodes.download_reference):
                continue  # a file of docs/ that is no page: Sphinx's own download
        if docname is not None:
            new = addnodes.pending_xref(
                "",
                refdomain="doc",
                reftarget=docname,
                reftargetid=anchor,
                refdoc=app.env.docname,
                reftype="myst",
                refexplicit=node.get("refexplicit", True),
            )
        else:
            uri = posixpath.join(repository_url, relative) + (f"#{anchor}" if anchor else "")
            new = nodes.reference("", "", refuri=uri, internal=False)
        new.source, new.line = node.source, node.line
        new.extend(child.deepcopy() for child in node.children)
        node.replace_self(new)


def _source_backlink_targets(app, doctree: nodes.document, docname: str) -> None:
    """Give each documented object the id that its ``[docs]`` link on the highlighted source page names.

    ``sphinx.ext.viewcode`` writes those links as ``<page>#<path>.<name>`` with one ``<path>`` per source
    module: the module path under which the first object of that module was documented. The pages here
    document one module's objects under two paths: ``sb3_ad3.AD3`` (where the package exports it) and
    ``sb3_ad3.ad3.ad3.sign_of`` (which it does not export); ``sb3_ad3.envs.BatchedModel`` and
    ``sb3_ad3.envs.batched.ScalarMath``; ``sb3_ad3.UAD3``'s inherited members and
    ``sb3_ad3.common.virtual_agents.VirtualAgentsMixin``. The link of the second would name
    ``sb3_ad3.sign_of``, an id no page has: such an object gets that id too (beside its own)."""
    modules = getattr(app.env, "_viewcode_modules", {})
    follow = app.config.viewcode_follow_imported_members
    for signode in doctree.findall(addnodes.desc_signature):
        module, fullname = signode.get("module"), signode.get("fullname")
        if not module or not fullname:
            continue
        source = module
        if follow:
            source = app.emit_firstresult("viewcode-follow-imported", module, fullname) or viewcode._get_full_modname(
                module, fullname
            )
        entry = modules.get(source)
        if not entry or entry[2].get(fullname) != docname:
            continue  # no [docs] link to this page for it
        target = f"{entry[3]}.{fullname}"
        if target not in signode["ids"]:
            signode["ids"].append(target)


def setup(app):
    # before Sphinx's collector of downloads, so that the replaced links are not copied into the build
    app.connect("doctree-read", _repository_links, priority=400)
    # once every page is read: viewcode's links are all known then
    app.connect("doctree-resolved", _source_backlink_targets)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
