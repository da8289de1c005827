#!/usr/bin/python3
"""The tour runner's own test: on documents made to fail (tests/tour/fixtures/) it must fail,
naming the document, the line and the command; budgets and skips must be what it says.

    self_test.py --source SRC --build BUILD [--python PY]
"""
import argparse
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = "tests/tour/fixtures"


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--source", required=True)
    p.add_argument("--build", required=True)
    p.add_argument("--python", default="/usr/bin/python3")
    a = p.parse_args()
    failed = []

    def tour(fixture, *options):
        r = subprocess.run([sys.executable, os.path.join(HERE, "run_tour.py"), "--source",
                            a.source, "--build", a.build, "--python", a.python, "--discard",
                            *options, f"{FIXTURES}/{fixture}"],
                           capture_output=True, text=True, timeout=120)
        return r.returncode, r.stdout + r.stderr

    def check(name, condition, out):
        print(("ok   " if condition else "FAIL ") + name)
        if not condition:
            failed.append(name)
            print("    | " + out.rstrip().replace("\n", "\n    | "))

    rc, out = tour("broken_command.md")
    doc = f"{FIXTURES}/broken_command.md"
    check("a wrong shell command fails the run", rc == 1, out)
    check("... naming the document, its line and the command",
          f"{doc}:9: in the ```sh block at line 6: exit status 1:\n"
          "    $fmeanet graph validate no_such_graph.json" in out, out)
    check("... with the command's own error", "no_such_graph.json: no such file" in out, out)
    check("... after running the commands before it",
          re.search(rf"ok .* {re.escape(doc)}:8 ", out) is not None, out)
    check("... and none after it", f"{doc}:10" not in out, out)

    rc, out = tour("broken_python.md")
    doc = f"{FIXTURES}/broken_python.md"
    check("a python block that raises fails the run", rc == 1, out)
    check("... naming the document and the line that raised",
          f"{doc}:12: in the ```python block at line 10: ValueError" in out and
          "fmeanet.forward(tables, [[1.0, 0.0]])" in out, out)
    check("... the blocks sharing one session (the first one passed)",
          re.search(rf"ok .* {re.escape(doc)}:4 ", out) is not None, out)

    rc, out = tour("budgets.md", "--dry-run")
    check("a dry run of long commands passes", rc == 0, out)
    for rewrite in ("--steps 500000 -> --steps 3000",
                    "--preset quick -> --preset quick --set total_agent_steps=3000",
                    "--seeds 3 -> --seeds 1",
                    "--deployment-rounds 20 -> --deployment-rounds 2",
                    "--episodes-per-map 5 -> --episodes-per-map 1"):
        check(f"budget {rewrite}", rewrite in out, out)
    check("... a comment is left as written", "# a comment --steps 9" in out, out)
    check("... render's --steps is no training budget",
          "$fmeanet render --steps 50 --out map.png" in out and "--steps 50 ->" not in out, out)
    check("... a cpp block is skipped with its reason", "```cpp block: a C++ fragment" in out, out)

    rc, out = tour("unbudgeted.md", "--dry-run")
    check("a train without --steps is an error naming its line",
          rc == 1 and f"{FIXTURES}/unbudgeted.md:4: `fmeanet train` without --steps" in out, out)

    rc, out = tour("unknown_language.md", "--dry-run")
    check("a block of a language the runner does not know is an error",
          rc == 1 and f"{FIXTURES}/unknown_language.md:3: a ```zsh block" in out, out)

    print(f"{len(failed)} failed" if failed else "all passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
