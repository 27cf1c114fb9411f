"""The documentation pages the README tests read: the README and the guides of the site.

Text moves between the README and the guides (docs/guides/*.md); the tests read them all, so a
moved example, figure, name or command is checked wherever it now lives.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
GUIDES = ROOT / "docs" / "guides"
#: The guides in the order of the site's table of contents (``docs/index.md``), which is the
#: order the README had them in: an option in the prose belongs to the command named before it.
GUIDE_ORDER = re.findall(r"^guides/([\w-]+)$", (ROOT / "docs" / "index.md").read_text(), re.M)
#: The pages whose examples run and whose figures, names, paths and commands are checked.
PAGES = [README, *(GUIDES / f"{name}.md" for name in GUIDE_ORDER)]
#: Every Markdown page of the site that is written by hand (links and commands are checked).
SITE_PAGES = [*PAGES, *sorted((ROOT / "docs").glob("*.md")), ROOT / "CHANGELOG.md"]


def joined(pages: list[Path]) -> str:
    """The pages' text, one after the other (each ends with a line break)."""
    return "\n".join(p.read_text() for p in pages)


def command_directives(text: str) -> list[str]:
    """The commands of the ``{command}`` blocks: the site runs each while it builds."""
    return re.findall(r"^```\{command\} (.+)$", text, flags=re.M)


def example_directives(text: str) -> list[str]:
    """The scripts of the ``{example}`` blocks: the site runs each while it builds."""
    return re.findall(r"^```\{example\} (\S+)", text, flags=re.M)
