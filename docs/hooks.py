"""MkDocs hook: the site's guide is the README itself, so the two never drift.

`docs/index.md` holds the marker line below; at build time it is replaced by README.md, with the
README's relative links rewritten for the site (docs/kernel.md -> kernel.md, native/README.md ->
native.md) so that the strict build checks them like any other link. native/README.md (the Rust
workspace) becomes the page native.md the same way, and options.md is generated from the
sampler and reconstructor options records (``sparsescan.options.options_table``), so the tables
are the declarations themselves.
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File

MARKER = "<!-- include: README.md -->"
ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
# Files outside docs/ that the README links to, and the page each becomes on the site.
OUTSIDE_PAGES = {"native/README.md": "native.md"}
DOCS_LINK = re.compile(r"\]\(docs/")


def _site_links(text: str) -> str:
    text = DOCS_LINK.sub("](", text)
    for source, page in OUTSIDE_PAGES.items():
        text = text.replace(f"]({source})", f"]({page})")
    return text


def _options_page() -> str:
    import sys

    sys.path.insert(0, str(ROOT / "src"))
    from sparsescan.options import options_table
    from sparsescan.reconstruct.registry import RECONSTRUCTORS
    from sparsescan.sampling.registry import SAMPLERS

    parts = ["# Options of every sampler and reconstructor\n",
             "Generated from each method's options record when the site is built: the record is the one "
             "source of the options' defaults, checks, CLI flags (`--name`, with `_` as `-`) and, for a "
             "sampler, what it stores in `Acquisition.params`. Every sampler also takes `rng` (`--seed`).\n",
             "## Samplers\n"]
    for name, entry in SAMPLERS.items():
        parts += [f"### `{name}`\n", f"{entry.help} Record: `{entry.options.__name__}`.\n",
                  options_table(entry.options)]
    parts.append("## Reconstructors\n")
    for name, entry in RECONSTRUCTORS.items():
        parts += [f"### `{name}`\n", f"{entry.description} Record: `{entry.options.__name__}`.\n",
                  options_table(entry.options)]
    return "\n".join(parts)


def on_files(files, config):
    for source, page in OUTSIDE_PAGES.items():
        files.append(File.generated(config, page, content=(ROOT / source).read_text(encoding="utf-8")))
    files.append(File.generated(config, "options.md", content=_options_page()))
    return files


def on_page_markdown(markdown: str, page, config, files) -> str:
    if MARKER not in markdown:
        return markdown
    return markdown.replace(MARKER, _site_links(README.read_text(encoding="utf-8")))
