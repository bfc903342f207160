#!/usr/bin/env python3
"""Every relative link and anchor in README.md and docs/ resolves.

    links_test.py SOURCE_DIR

A link [text](path#anchor) outside code resolves when path (relative to the
file that holds it) names a file or folder of the repository, and anchor,
where given, is the GitHub slug of a heading of the Markdown file it names
(or of the file itself for a bare #anchor). External links (scheme://,
mailto:) are not fetched. Prints one line per broken link; exit 1 if any.
"""
import os
import re
import sys

root = os.path.abspath(sys.argv[1])
files = [os.path.join(root, "README.md")]
for base, _, names in os.walk(os.path.join(root, "docs")):
    files += [os.path.join(base, n) for n in sorted(names) if n.endswith(".md")]

LINK = re.compile(r"(?<!!)\[(?:[^\]\\]|\\.)*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def prose(path):
    """The file's lines outside fenced code blocks, with inline code removed."""
    out, fence = [], False
    for number, line in enumerate(open(path, encoding="utf-8"), 1):
        if line.lstrip().startswith("```"):
            fence = not fence
            continue
        if not fence:
            out.append((number, re.sub(r"`[^`]*`", "", line)))
    return out


def slug(heading):
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`", "", heading.strip().lower())
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link in a heading keeps its text
    text = re.sub(r"[^\w\- ]", "", text, flags=re.UNICODE)
    return text.replace(" ", "-")


anchors_of = {}


def anchors(path):
    if path not in anchors_of:
        seen, found, fence = {}, set(), False
        for line in open(path, encoding="utf-8"):
            if line.lstrip().startswith("```"):
                fence = not fence
            m = re.match(r"(#{1,6})\s+(.*?)\s*#*\s*$", line)
            if fence or not m:
                continue
            s = slug(m.group(2))
            n = seen.get(s, 0)
            seen[s] = n + 1
            found.add(s if n == 0 else f"{s}-{n}")
        anchors_of[path] = found
    return anchors_of[path]


broken, checked = [], 0
for f in files:
    for number, line in prose(f):
        for target in LINK.findall(line):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):
                continue  # http:, https:, mailto:
            checked += 1
            path, _, anchor = target.partition("#")
            dest = os.path.normpath(os.path.join(os.path.dirname(f), path)) if path else f
            where = f"{os.path.relpath(f, root)}:{number}: {target}"
            if not dest.startswith(root) or not os.path.exists(dest):
                broken.append(f"{where}: no such file or folder")
            elif anchor and dest.endswith(".md") and anchor not in anchors(dest):
                broken.append(f"{where}: no heading with anchor #{anchor}")
for b in broken:
    print(f"FAIL: {b}")
print(f"links: {checked - len(broken)} passed, {len(broken)} failed")
sys.exit(1 if broken else 0)
