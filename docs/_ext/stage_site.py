"""Stage the documentation site's sources in the build tree and generate its reference pages.

    stage_site.py --source DOCS --stage STAGE --runner XSQ_EXPERIMENT

copies DOCS (the repository's docs/ folder, but for api/, Doxygen's) to STAGE, keeping the
modification times of the files that did not change and removing the ones that left DOCS, then
writes the pages generated from the build into STAGE/reference/generated/:

- keys.md: every configuration key (xsq_config_key_count / xsq_config_key_info: name, type and
  description, with its default), each one a ``confkey`` object of the site, so the search finds
  it by name and it has its own anchor;
- registry.md: the algorithms (xsq_agent_algorithm_count / _name) and the environments
  (xsq_env_type_count / _name) of this build, with each environment's parameters from
  ``xsq-experiment --list-envs`` (a table linking each key's entry, or the text as printed where
  a line does not parse);
- runner-options.md: ``xsq-experiment --help``;
- the Markdown files of the repository outside docs/ that are reference pages of the site
  (REPOSITORY_PAGES: the summary.json schema), copied; a link to such a file from a page leads
  to its page (xsq_site.py).

The package ``xsq`` is imported from PYTHONPATH with the libxsq of XSQ_LIBRARY (the docs target
sets both to the build's). Nothing is written outside STAGE. A generated page is rewritten only
when its text changes.
"""

import argparse
import filecmp
import os
import re
import shutil
import subprocess
import sys

GENERATED = os.path.join("reference", "generated")
# Doxygen's main page (docs/api, top level only), and what Python or a local build leave.
TOP_SKIPPED_DIRS = {"api"}
SKIPPED_DIRS = {"__pycache__", "_build"}
# Repository files (outside docs/) that are pages of the site: path -> page in the staging copy.
REPOSITORY_PAGES = {
    "apps/xsq-experiment/SUMMARY_SCHEMA.md": "reference/generated/summary-schema.md",
}


def sync(source, stage):
    """Make `stage` a copy of `source` (but for SKIPPED_DIRS and the generated pages)."""
    kept = set()
    for root, dirs, files in os.walk(source):
        dirs[:] = sorted(d for d in dirs if d not in SKIPPED_DIRS
                         and not (root == source and d in TOP_SKIPPED_DIRS))
        rel_root = os.path.relpath(root, source)
        for name in files:
            rel = os.path.normpath(os.path.join(rel_root, name))
            if rel.startswith(GENERATED + os.sep):
                raise SystemExit("stage_site.py: %s: docs/%s is written by the build; remove it "
                                 "from the source tree" % (rel, GENERATED))
            src = os.path.join(root, name)
            dst = os.path.join(stage, rel)
            kept.add(rel)
            if os.path.isfile(dst) and filecmp.cmp(src, dst, shallow=False):
                continue
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            shutil.copy2(src, dst)
    for root, dirs, files in os.walk(stage, topdown=False):
        rel_root = os.path.relpath(root, stage)
        for name in files:
            rel = os.path.normpath(os.path.join(rel_root, name))
            if rel not in kept and not rel.startswith(GENERATED + os.sep):
                os.remove(os.path.join(root, name))
        if root != stage and not os.listdir(root):
            os.rmdir(root)


def write(path, text):
    """Write `text` to `path` unless it holds it already (so Sphinx sees no change)."""
    if os.path.isfile(path):
        with open(path, encoding="utf-8") as f:
            if f.read() == text:
                return
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path + ".tmp", "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def inline(text):
    """`text` as Markdown inline text: the characters MyST would read as markup escaped."""
    return re.sub(r"([\\`*_\[\]<>|{}$#])", r"\\\1", text)


def code(text):
    """`text` as an inline code span."""
    fence = "``" if "`" in text else "`"
    return "%s%s%s" % (fence, text, fence) if fence == "`" else "`` %s ``" % text


def keys_page(xsq):
    keys = xsq.config_keys()
    if not keys:
        raise SystemExit("stage_site.py: xsq.config_keys() is empty")
    defaults = xsq.Config()
    groups = {}
    for name, kind, doc in keys:
        prefix = name.split(".", 1)[0] if "." in name else ""
        groups.setdefault(prefix, []).append((name, kind, doc))
    out = ["# Configuration keys", "",
           "Every key of this build's configuration registry (`xsq_config_key_count`, "
           "`xsq_config_key_info`; `xsq.config_keys()` in Python), with its type, its default "
           "and its description, generated when the site is built, so a key an algorithm or an "
           "environment registers appears here with no other edit. A key is set with "
           "`xsq_config_set_*` in C, `xsq.Config(...)` in Python and `--set KEY=VALUE` (or swept "
           "with `--grid`) in [the runner](runner-options.md); the ranges are in "
           "`xsq-experiment --keys-reference`.", "",
           "%d keys in %d groups." % (len(keys), len(groups)), ""]
    for prefix in sorted(groups, key=lambda p: (p != "", p)):
        title = "Keys without a prefix" if not prefix else "`%s.*`" % prefix
        out += ["## %s" % title, ""]
        for name, kind, doc in groups[prefix]:
            try:
                default = defaults.get_text(name)
            except xsq.XsqError as e:  # every registered key has a default
                raise SystemExit("stage_site.py: the default of %s: %s" % (name, e))
            out += ["```{confkey} %s" % name,
                    "*%s*, default %s: %s" % (kind, code(default) if default else "empty",
                                              inline(doc) if doc else "(no description)"),
                    "```", ""]
    return "\n".join(out)


def run(runner, *args):
    done = subprocess.run([runner, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True)
    if done.returncode != 0:
        raise SystemExit("stage_site.py: %s %s failed (exit %d): %s"
                         % (runner, " ".join(args), done.returncode, done.stderr.strip()))
    return done.stdout


def fenced(text, lang="text"):
    fence = "```"
    while fence in text:
        fence += "`"
    return "%s%s\n%s\n%s" % (fence, lang, text.rstrip("\n"), fence)


ENV_HEADER_RE = re.compile(r"^(\S+)  (.*)$")
ENV_PARAM_RE = re.compile(r"^\s+(\w+) = (.*?)  \((env\.[\w.]+), an? (\w+)\) (.*)$")


def parse_list_envs(text, environments):
    """`xsq-experiment --list-envs` as {name: (description, [(param, default, key, kind, doc)] or
    None where a line of its block does not parse, raw block)}."""
    blocks, name = {}, None
    for line in text.splitlines():
        m = ENV_HEADER_RE.match(line)
        if m and m.group(1) in environments:
            name = m.group(1)
            blocks[name] = [m.group(2), [], [line]]
        elif name is not None and line.strip():
            blocks[name][2].append(line)
            p = ENV_PARAM_RE.match(line)
            if p and blocks[name][1] is not None:
                blocks[name][1].append(p.groups())
            else:
                blocks[name][1] = None
    return {k: (v[0], v[1], "\n".join(v[2])) for k, v in blocks.items()}


def keys_cell(keys):
    return ", ".join("{confkey}`%s`" % k for k in keys) if keys else "none of its own"


def registry_page(xsq, runner):
    algorithms = xsq.algorithms()
    environments = xsq.environments()
    if not algorithms or not environments:
        raise SystemExit("stage_site.py: no algorithm or no environment registered")
    listed = run(runner, "--list-algorithms").split()
    if listed != algorithms:
        raise SystemExit("stage_site.py: xsq-experiment --list-algorithms (%s) is not the "
                         "library's list (%s)" % (listed, algorithms))
    envs = parse_list_envs(run(runner, "--list-envs"), environments)
    missing = [e for e in environments if e not in envs]
    if missing:
        raise SystemExit("stage_site.py: xsq-experiment --list-envs does not list %s" % missing)
    keys = [k[0] for k in xsq.config_keys()]
    out = ["# Algorithms and environments", "",
           "The algorithms and environments registered in this build, listed from the library "
           "when the site is built (`xsq_agent_algorithm_count` / `xsq_agent_algorithm_name`, "
           "`xsq_env_type_count` / `xsq_env_type_name`; `xsq.algorithms()` and "
           "`xsq.environments()` in Python; `xsq-experiment --list-algorithms` and "
           "`--list-envs`), so an algorithm or an environment added to the tree appears here. "
           "What the algorithms compute is in [what the agents compute](../../algorithms.md); "
           "every key is in [the keys reference](keys.md).", "",
           "%d algorithms, %d environments." % (len(algorithms), len(environments)), "",
           "## Algorithms", "",
           "| # | name (`xsq_agent_create`, `--algorithms`) | keys of its own section |",
           "|---|---|---|"]
    for i, name in enumerate(algorithms):
        own = [k for k in keys if k.startswith(name + ".")]
        out.append("| %d | %s | %s |" % (i, code(name), keys_cell(own)))
    out += ["", "## Environments", "",
            "| # | name (`xsq_env_create`, `--env NAME`) | what it is |", "|---|---|---|"]
    for i, name in enumerate(environments):
        out.append("| %d | [%s](env-%s) | %s |" % (i, code(name), name, inline(envs[name][0])))
    out += ["", "Each environment's parameters, the `P=V` of `--env NAME:P=V,...` (or the key with "
            "`--set`, `xsq.Config` or `xsq_config_set_*`), as `xsq-experiment --list-envs` "
            "prints them:", ""]
    for name in environments:
        description, params, raw = envs[name]
        out += ["(env-%s)=" % name, "", "### %s" % code(name), "", inline(description), ""]
        if params is None:
            out += [fenced(raw), ""]
            continue
        if not params:
            out += ["No parameters.", ""]
            continue
        out += ["| parameter | default | key | meaning |", "|---|---|---|---|"]
        for param, default, key, kind, doc in params:
            out.append("| %s | %s | {confkey}`%s` (%s) | %s |"
                       % (code(param), code(default) if default else "empty", key, kind,
                          inline(doc)))
        out.append("")
    return "\n".join(out)


def runner_page(runner):
    version = run(runner, "--version").strip()
    return "\n".join([
        "# The runner's options", "",
        "`xsq-experiment --help` of this build (%s), generated when the site is built. The "
        "protocol it runs is described in [the experiment protocol](../../protocol.md), sweeps "
        "on a cluster in [running sweeps on a cluster](../../cluster.md), and the keys of "
        "`--set` and `--grid` in [the keys reference](keys.md)." % code(version), "",
        fenced(run(runner, "--help")), ""])


def check_api_pages(repository, source):
    """Every public header has its Breathe section: each capi/include/xsq/*.h (and *.h.in) in
    reference/api/c.md, the plugin author's headers in reference/api/plugin.md."""
    wanted = {"c.md": [], "plugin.md": ["xsq/sys/plugin.h", "xsq/pair.h"]}
    include = os.path.join(repository, "capi", "include", "xsq")
    for name in sorted(os.listdir(include)):
        if name.endswith(".h") or name.endswith(".h.in"):
            wanted["c.md"].append("xsq/" + name[:-3] if name.endswith(".in") else "xsq/" + name)
    for page, headers in wanted.items():
        with open(os.path.join(source, "reference", "api", page), encoding="utf-8") as f:
            text = f.read()
        missing = [h for h in headers if "```{doxygenfile} %s\n" % h not in text]
        if missing:
            raise SystemExit("stage_site.py: docs/reference/api/%s has no section for %s: add "
                             "one (a ```{doxygenfile} HEADER``` block under its heading)"
                             % (page, ", ".join(missing)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--source", required=True, help="the repository's docs/ folder")
    parser.add_argument("--stage", required=True, help="the staging folder (build tree)")
    parser.add_argument("--runner", required=True, help="the built xsq-experiment")
    args = parser.parse_args()
    source = os.path.realpath(args.source)
    stage = os.path.realpath(args.stage)
    if stage == source or stage.startswith(source + os.sep):
        raise SystemExit("stage_site.py: the staging folder %s is inside the source folder %s"
                         % (stage, source))
    if not os.path.isfile(os.path.join(source, "conf.py")):
        raise SystemExit("stage_site.py: %s has no conf.py" % source)
    check_api_pages(os.path.dirname(source), source)
    os.makedirs(stage, exist_ok=True)
    sync(source, stage)

    import xsq  # from PYTHONPATH, with XSQ_LIBRARY's libxsq

    generated = os.path.join(stage, GENERATED)
    write(os.path.join(generated, "keys.md"), keys_page(xsq))
    write(os.path.join(generated, "registry.md"), registry_page(xsq, args.runner))
    write(os.path.join(generated, "runner-options.md"), runner_page(args.runner))
    repository = os.path.dirname(source)
    for path, page in REPOSITORY_PAGES.items():
        with open(os.path.join(repository, path), encoding="utf-8") as f:
            write(os.path.join(stage, page), f.read())
    return 0


if __name__ == "__main__":
    sys.exit(main())
