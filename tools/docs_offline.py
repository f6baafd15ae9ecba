"""Check that a built documentation site loads nothing from another host.

Usage: ``python tools/docs_offline.py docs/_build/html`` -- exits 1 and lists each page and
asset that a browser would fetch from elsewhere (a ``<script src>``, ``<link href>`` of a
stylesheet, icon or preload, ``<img>``, ``<iframe>``, ``<source>`` or a CSS ``url(...)`` /
``@import`` on another host). Plain links (``<a href>``) to other sites are fine: following
one is the reader's choice.
"""

from __future__ import annotations

import re
import sys
from html.parser import HTMLParser
from pathlib import Path

REMOTE = re.compile(r"^(https?:)?//", re.I)
CSS_URL = re.compile(r"""(?:url\(\s*['"]?|@import\s+['"])((?:https?:)?//[^'")\s]+)""", re.I)


class _Assets(HTMLParser):
    def __init__(self):
        super().__init__()
        self.remote: list[str] = []
        self._style = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        urls = []
        if tag in ("script", "img", "iframe", "source", "audio", "video", "embed"):
            urls.append(a.get("src"))
        if tag == "link" and (a.get("rel") or "").lower() not in ("canonical", "alternate"):
            urls.append(a.get("href"))
        if tag == "object":
            urls.append(a.get("data"))
        self.remote += [u for u in urls if u and REMOTE.match(u)]
        self.remote += CSS_URL.findall(a.get("style") or "")
        self._style = tag == "style"

    def handle_endtag(self, tag):
        if tag == "style":
            self._style = False

    def handle_data(self, data):
        if self._style:
            self.remote += CSS_URL.findall(data)


def remote_assets(site: Path) -> dict[str, list[str]]:
    """``{file: [remote URLs]}`` for every HTML and CSS file of ``site`` that has any."""
    found = {}
    for path in sorted(site.rglob("*")):
        if path.suffix == ".html":
            p = _Assets()
            p.feed(path.read_text(encoding="utf-8", errors="replace"))
            urls = p.remote
        elif path.suffix == ".css":
            urls = CSS_URL.findall(path.read_text(encoding="utf-8", errors="replace"))
        else:
            continue
        if urls:
            found[str(path.relative_to(site))] = sorted(set(urls))
    return found


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    site = Path(argv[0] if argv else "docs/_build/html")
    if not (site / "index.html").is_file():
        print(f"docs_offline: no site at {site}", file=sys.stderr)
        return 2
    found = remote_assets(site)
    for page, urls in found.items():
        print(f"docs_offline: {page} loads {', '.join(urls)}", file=sys.stderr)
    if found:
        print(f"docs_offline: {len(found)} file(s) load assets from other hosts", file=sys.stderr)
        return 1
    print(f"docs_offline: {site} loads nothing from another host")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
