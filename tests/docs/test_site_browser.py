"""The documentation site in a real browser (ctest docs.site_browser, label docs).

    test_site_browser.py --site BUILD/docs/site --built ON|OFF [--chromium PATH] [--shots DIR]

Serves the built site over http on a loopback port (http.server in a thread) and drives headless
Chromium (--dump-dom after the page's scripts ran, with --virtual-time-budget; --screenshot) to
check that
- the home page, a reference page (the C API, from Breathe) and the keys reference render, with
  the content that a broken build would lack;
- the search page, search.html?q=xsq.delta, lists the key's entry, and its link leads to the
  key's anchor on the keys page;
- no page logs anything to the console (an uncaught JavaScript error, a failed resource load or a
  console.error is a failure) and the server saw no request for a missing file.
Screenshots of the home page, the C API page and the search results go to --shots (default
/tmp/site-shots). Exit 77 (ctest's SKIP_RETURN_CODE) with the reason when Chromium is missing or
the site was not built (XSQ_BUILD_DOCS=OFF, a sanitizer build).
"""

import argparse
import functools
import html.parser
import http.server
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import urllib.parse

SKIP = 77
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--hide-scrollbars",
                  "--enable-logging=stderr", "--v=0", "--window-size=1280,900"]
# Chromium's log line of a console message: [pid:tid:date:INFO:CONSOLE:LINE] "text", source: URL
CONSOLE_RE = re.compile(r":CONSOLE[:(]\d*\)?\]\s*(.*)$")


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    missing = []  # paths of the site's files that were requested and not found

    def log_message(self, *args):
        pass

    def send_error(self, code, message=None, explain=None):
        path = urllib.parse.urlsplit(self.path).path
        if code == 404 and path != "/favicon.ico":
            QuietHandler.missing.append(path)
        super().send_error(code, message, explain)


class Links(html.parser.HTMLParser):
    """Every <a href> of a document, with its text, and every id."""

    def __init__(self):
        super().__init__()
        self.links = []  # (href, text)
        self.ids = set()
        self._open = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if attrs.get("id"):
            self.ids.add(attrs["id"])
        if tag == "a":
            self._open.append([attrs.get("href") or "", ""])

    def handle_data(self, data):
        for link in self._open:
            link[1] += data

    def handle_endtag(self, tag):
        if tag == "a" and self._open:
            href, text = self._open.pop()
            self.links.append((href, " ".join(text.split())))


def parse(text):
    p = Links()
    p.feed(text)
    return p


class Browser:
    def __init__(self, chromium, base):
        self.chromium = chromium
        self.base = base
        self.console = []  # (url, message)

    def _run(self, url, extra):
        profile = tempfile.mkdtemp(prefix="xsq-site-chromium-")
        try:
            cmd = [self.chromium] + CHROMIUM_FLAGS + ["--user-data-dir=" + profile,
                                                      "--virtual-time-budget=10000"] + extra
            done = subprocess.run(cmd + [url], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  universal_newlines=True, errors="replace", timeout=180)
        finally:
            shutil.rmtree(profile, ignore_errors=True)
        for line in done.stderr.splitlines():
            m = CONSOLE_RE.search(line)
            if m:
                self.console.append((url, m.group(1)))
        check(done.returncode == 0, "chromium exited with %d on %s:\n%s"
              % (done.returncode, url, done.stderr[-3000:]))
        return done.stdout

    def load(self, path, shot):
        """The document of `path` after its scripts ran; its screenshot into `shot`."""
        if os.path.exists(shot):
            os.remove(shot)
        text = self._run(self.base + path, ["--dump-dom", "--screenshot=" + shot])
        check("<body" in text, "chromium gave no document for %s: %r" % (path, text[:300]))
        # A blank page makes a PNG of a few kB; a rendered one of over 50 kB.
        check(os.path.isfile(shot) and os.path.getsize(shot) > 20000,
              "no screenshot of %s in %s, or a blank one" % (path, shot))
        return text


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--site", required=True)
    parser.add_argument("--built", required=True, help="XSQ_BUILD_DOCS of the build (ON/OFF)")
    parser.add_argument("--chromium", default=os.environ.get("XSQ_CHROMIUM", "/usr/bin/chromium"))
    parser.add_argument("--shots", default="/tmp/site-shots")
    args = parser.parse_args()

    if args.built.upper() not in ("ON", "1", "TRUE", "YES"):
        print("skipped: the documentation site is not built here (it is with -DXSQ_BUILD_DOCS=ON, "
              "not in a sanitizer build)")
        return SKIP
    if not (os.path.isfile(args.chromium) and os.access(args.chromium, os.X_OK)):
        print("skipped: chromium is not installed (%s; apt-get install chromium)" % args.chromium)
        return SKIP
    site = os.path.abspath(args.site)
    if not os.path.isfile(os.path.join(site, "index.html")):
        print("skipped: the documentation site was not built (%s/index.html is missing; "
              "cmake --build BUILD --target docs)" % site)
        return SKIP

    handler = functools.partial(QuietHandler, directory=site)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    base = "http://127.0.0.1:%d/" % server.server_address[1]
    browser = Browser(args.chromium, base)
    os.makedirs(args.shots, exist_ok=True)
    try:
        # The home page: its title, its text and the sections in furo's navigation.
        home = browser.load("index.html", os.path.join(args.shots, "home.png"))
        check("<title>libxsq" in home, "home page: no <title>libxsq...")
        check("XSQ-Learning" in home and "Where to look" in home, "home page: its text is missing")
        nav = {text for href, text in parse(home).links if "sidebar" not in href}
        for section in ("Getting started", "Tutorials", "How-to guides", "Reference",
                        "Explanation", "Results"):
            check(section in nav, "home page: no link to the section %r (links: %s)"
                  % (section, sorted(nav)[:40]))
        check('class="sidebar-tree"' in home, "home page: furo's navigation is missing")

        # A reference page from Breathe: the C API with its functions.
        capi = browser.load("reference/api/c.html",
                            os.path.join(args.shots, "reference-c-api.png"))
        ids = parse(capi).ids
        for fn in ("xsq_config_key_info", "xsq_agent_create", "xsq_env_create", "xsq_last_error"):
            check("c." + fn in ids, "C API page: no entry for %s" % fn)
        check("c.xsq_status" in ids, "C API page: no entry for the type xsq_status")

        # The keys reference: xsq.delta's entry.
        keys = browser.load("reference/generated/keys.html",
                            os.path.join(args.shots, "reference-keys.png"))
        key_ids = parse(keys).ids
        delta_ids = [i for i in key_ids if i.startswith("confkey-") and "delta" in i]
        check(delta_ids, "keys page: no anchor of xsq.delta (ids: %s)"
              % sorted(i for i in key_ids if i.startswith("confkey-"))[:20])

        # The search: xsq.delta finds its entry, and the result's link leads to it.
        results = browser.load("search.html?q=xsq.delta", os.path.join(args.shots, "search.png"))
        m = re.search(r'(?s)<ul class="search">(.*?)</ul>', results)
        check(m, "search page: no result list (the search did not run): %s"
              % re.sub(r"\s+", " ", results)[-1500:])
        found = [(href, text) for href, text in parse(m.group(1)).links]
        check(found, "search page: searching for xsq.delta found nothing")
        hit = [(href, text) for href, text in found if text == "xsq.delta"]
        check(hit, "search page: no result named xsq.delta among %s" % found[:10])
        href = urllib.parse.urlsplit(urllib.parse.urljoin(base + "search.html", hit[0][0]))
        check(href.path == "/reference/generated/keys.html",
              "search page: xsq.delta's result links to %s, not the keys page" % href.path)
        check(href.fragment in key_ids and href.fragment in delta_ids,
              "search page: xsq.delta's result links to #%s, not an anchor of its entry (%s)"
              % (href.fragment, delta_ids))
        # The first result leads there too (the key's own entry, or its index entry).
        first = urllib.parse.urlsplit(urllib.parse.urljoin(base + "search.html", found[0][0]))
        check((first.path, first.fragment) == (href.path, href.fragment),
              "search page: the first result is not xsq.delta's entry: %s" % found[:5])

        check(not browser.console, "the pages logged to the console:\n" + "\n".join(
            "  %s: %s" % c for c in browser.console))
        check(not QuietHandler.missing, "requests for missing files: %s" % QuietHandler.missing)
    except Failure as e:
        print("FAILED: %s" % e)
        return 1
    finally:
        server.shutdown()
        server.server_close()
    pages = sum(1 for root, _, files in os.walk(site) for f in files if f.endswith(".html"))
    print("ok: home, the C API, the keys reference and the search for xsq.delta render with no "
          "console message; %d HTML pages; screenshots in %s" % (pages, args.shots))
    return 0


if __name__ == "__main__":
    sys.exit(main())
