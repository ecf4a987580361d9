"""Run by ctest (readme.homes): every section of the long README of 1.0.x still has a home, and
README.md stays short.

1. readme_homes.txt (this folder) lists each heading of that README with the pages that now hold
   its text (PATH#ANCHOR). Each page must exist and have a heading whose anchor is ANCHOR: the
   MyST slug the documentation site gives it (headings up to level 4; lower case, spaces to '-',
   punctuation dropped, '-1', '-2', ... for repeats), which is also GitHub's for README.md.
2. When ROOT is a git checkout holding the last commit with the long README (OLD_COMMIT), the list
   must name exactly that README's headings, in order (fenced code blocks' '#' lines are not
   headings): a heading left out of the list fails too. Outside a checkout this part is skipped
   with a note.
3. README.md has at most MAX_LINES lines.
4. The fenced blocks of README's "Quick start" (the two commands) are in
   docs/getting-started/install.md and those of "A first Python script" in
   docs/getting-started/first-python-script.md, character for character, so the pages cannot
   drift apart (a package added to the install line goes into both).

    readme_homes.py ROOT
"""
import os
import re
import subprocess
import sys

MAX_LINES = 200
OLD_COMMIT = "ca058c8"  # main before issue 33: README.md of 1,851 lines
# README sections whose fenced blocks a page repeats (the page is the one the site shows).
SHARED_BLOCKS = [("Quick start", "docs/getting-started/install.md"),
                 ("A first Python script", "docs/getting-started/first-python-script.md")]
LIST = os.path.join(os.path.dirname(os.path.abspath(__file__)), "readme_homes.txt")


def slugify(title):
    """MyST's (mdit_py_plugins.anchors) slug of a heading's text: the text and inline code of the
    heading, markup dropped."""
    title = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", title)  # links and images: their text
    title = re.sub(r"[`*]", "", title)
    return re.sub(r"[^\w\u4e00-\u9fff\- ]", "", title.strip().lower().replace(" ", "-"))


def headings(text):
    """(level, text) of the Markdown headings of `text`, outside fenced code blocks."""
    out, fence = [], None
    for line in text.split("\n"):
        m = re.match(r"^ {0,3}(`{3,}|~{3,}|:{3,})", line)
        if m:
            mark = m.group(1)
            if fence is None:
                fence = mark
            elif mark[0] == fence[0] and len(mark) >= len(fence) and not line.strip()[len(mark):]:
                fence = None
            continue
        if fence is not None:
            continue
        m = re.match(r"^(#{1,6})[ \t]+(.*?)[ \t]*#*[ \t]*$", line)
        if m:
            out.append((len(m.group(1)), m.group(2)))
    return out


def anchors(text):
    """The anchors of a page's headings up to level 4, with MyST's numbering of repeats."""
    seen = set()
    for level, title in headings(text):
        if level > 4:
            continue
        slug, uniq, i = slugify(title), slugify(title), 1
        while uniq in seen:
            uniq = "%s-%d" % (slug, i)
            i += 1
        seen.add(uniq)
    return seen


def read_list():
    entries = []
    with open(LIST, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            line = line.rstrip("\n")
            if not line.strip() or line.startswith("#"):
                continue
            fields = line.split("\t")
            if len(fields) != 3 or not fields[0].isdigit() or not fields[2].split():
                raise SystemExit("%s:%d: expected LEVEL<TAB>HEADING<TAB>HOME [HOME ...], got %r"
                                 % (LIST, number, line))
            entries.append((number, int(fields[0]), fields[1], fields[2].split()))
    return entries


def main(root):
    failures = []
    entries = read_list()
    pages = {}
    for number, level, title, homes in entries:
        for home in homes:
            path, _, anchor = home.partition("#")
            if not anchor:
                failures.append("%s:%d: home '%s' of '%s' has no #anchor"
                                % (LIST, number, home, title))
                continue
            if path not in pages:
                full = os.path.join(root, path)
                pages[path] = anchors(open(full, encoding="utf-8").read()) \
                    if os.path.isfile(full) else None
            if pages[path] is None:
                failures.append("%s:%d: '%s' (README heading '%s'): no page %s"
                                % (LIST, number, home, title, path))
            elif anchor not in pages[path]:
                failures.append("%s:%d: '%s' (README heading '%s'): %s has no heading with the "
                                "anchor '%s' (its anchors: %s)"
                                % (LIST, number, home, title, path, anchor,
                                   ", ".join(sorted(pages[path]))))

    old = None
    if os.path.exists(os.path.join(root, ".git")):  # a folder, or a worktree's file
        try:
            old = subprocess.run(["git", "-C", root, "show", OLD_COMMIT + ":README.md"],
                                 capture_output=True, text=True)
        except OSError:  # no git
            old = None
    if old is not None and old.returncode == 0:
        want = headings(old.stdout)
        have = [(level, title) for _, level, title, _ in entries]
        if want != have:
            missing = [h for h in want if h not in have]
            extra = [h for h in have if h not in want]
            failures.append("%s does not list exactly the headings of README.md at %s, in order "
                            "(missing: %s; not in that README: %s)"
                            % (LIST, OLD_COMMIT, missing or "none", extra or "none"))
        else:
            print("the list names the %d headings of README.md at %s" % (len(want), OLD_COMMIT))
    else:
        print("note: %s is not a git checkout holding %s; the list is not compared with that "
              "README" % (root, OLD_COMMIT))

    with open(os.path.join(root, "README.md"), encoding="utf-8") as f:
        count = len(f.read().splitlines())
    if count > MAX_LINES:
        failures.append("README.md has %d lines, over %d: move detail into docs/ and leave a "
                        "pointer" % (count, MAX_LINES))
    with open(os.path.join(root, "README.md"), encoding="utf-8") as f:
        readme = f.read()
    for section, rel in SHARED_BLOCKS:
        part = re.search(r"(?ms)^## %s\n(.*?)(?=^## |\Z)" % re.escape(section), readme)
        page_path = os.path.join(root, rel)
        if not part:
            failures.append("README.md has no '## %s' section" % section)
            continue
        if not os.path.isfile(page_path):
            failures.append("no page %s" % rel)
            continue
        blocks = re.findall(r"(?ms)^```[a-z]*\n(.*?)^```", part.group(1))
        page = open(page_path, encoding="utf-8").read()
        if not blocks:
            failures.append("README.md's '%s' has no fenced block" % section)
        for block in blocks:
            if block not in page:
                failures.append("a block of README.md's '%s' is not in %s as written:\n%s"
                                % (section, rel, block))
    for failure in failures:
        print("FAIL:", failure)
    if failures:
        return 1
    print("%d README headings, each at home in %d pages; README.md %d lines (at most %d)"
          % (len(entries), len(pages), count, MAX_LINES))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: readme_homes.py ROOT")
    sys.exit(main(sys.argv[1]))
