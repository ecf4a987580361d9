"""Every commit since a tag has a subject of at most 72 characters (CONTRIBUTING.md).

    check_commit_subjects.py ROOT TAG

Exits 77 (ctest: skipped), saying why, where ROOT is not a git checkout, git is missing, or TAG
is not in the history (a shallow clone without tags). Fails listing each long subject with its
commit and its length in characters (not bytes).
"""
import shutil
import subprocess
import sys

LIMIT = 72


def git(root, *args):
    return subprocess.run(["git", "-C", root] + list(args), capture_output=True, text=True,
                          encoding="utf-8", errors="replace")


def main(argv):
    if len(argv) != 3:
        print("usage: check_commit_subjects.py ROOT TAG", file=sys.stderr)
        return 2
    root, tag = argv[1], argv[2]
    if shutil.which("git") is None:
        print("skipped: git is not installed (apt-get install git)")
        return 77
    if git(root, "rev-parse", "--is-inside-work-tree").returncode != 0:
        print("skipped: %s is not a git checkout" % root)
        return 77
    if git(root, "rev-parse", "--verify", "--quiet", tag + "^{commit}").returncode != 0:
        print("skipped: tag %s is not in %s's history (a shallow clone? git fetch --tags)"
              % (tag, root))
        return 77
    log = git(root, "log", "--format=%h%x09%s", tag + "..HEAD")
    if log.returncode != 0:
        print("git log %s..HEAD failed: %s" % (tag, log.stderr.strip()), file=sys.stderr)
        return 1
    commits = [line.split("\t", 1) for line in log.stdout.splitlines() if line]
    long = [(h, s) for h, s in commits if len(s) > LIMIT]
    for h, s in long:
        print("commit %s: subject of %d characters (at most %d): %s" % (h, len(s), LIMIT, s))
    if long:
        print("%d of %d commits since %s have a subject over %d characters; reword them "
              "(git rebase -i, reword) before they are merged" % (len(long), len(commits), tag,
                                                                  LIMIT))
        return 1
    print("%d commits since %s: every subject is at most %d characters"
          % (len(commits), tag, LIMIT))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
