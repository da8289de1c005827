#!/usr/bin/python3
"""Runs every command block of the tour documents, in order, as a new user would (issue 32).

    run_tour.py --source SRC --build BUILD [--python PY] [--learn required|absent|auto]
                [--python-module required|absent|auto] [--timeout S] [--dry-run]
                [--keep | --discard] DOC...

For each document (a path relative to SRC) the runner makes a fresh temporary folder holding a
copy of SRC/examples and a link `build` to BUILD, so the commands run there exactly as written in
a checkout (`fmeanet=build/cli/fmeanet`, `ws=examples/worksheets`, `PYTHONPATH=build/python`).
Then, in the order of the document:

- ```sh / ```bash / ```shell blocks: each command (a line, with its `\\` continuation lines,
  or as many lines as bash needs for a complete command) runs in one bash session per document
  (variables and `cd` carry over, `set -o pipefail`, stdin from /dev/null);
- ```python blocks: typed into one interpreter session per document (python_session.py, the
  interpreter the module was built for, PYTHONPATH=build/python), sharing one namespace and the
  files the shell blocks made;
- other blocks are not run, each kind for the reason in NOT_RUN below, printed; a block in a
  language the runner does not know is an error, so that nothing is skipped silently;
- the commands in EXCLUDED below are not run, each for its reason, printed; an entry that no
  longer matches a command of its document is an error.

Long commands run with small budgets: the flags of BUDGETS below, which the documents show,
get smaller values (printed with each command), and a long command that does not show its
budget flag is an error (it would run its default budget, minutes to hours). Python blocks run
unchanged.

A failing command fails the run, naming the document, the command's line and the command; the
rest of that document is not run (later commands need its outputs), the other documents are.
Exit status: 0 all ran and passed; 1 a failure or an error in a document; 77 (ctest's
SKIP_RETURN_CODE) all that ran passed but some needed a layer that was not built (the LibTorch
layers, `fmeanet-learn`, or the Python module), named in the output.
"""
import argparse
import json
import os
import re
import select
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))

SHELL_LANGUAGES = {"sh", "bash", "shell"}
PYTHON_LANGUAGES = {"python", "py", "python3"}
# Fenced blocks that are not commands, and why they are not run.
NOT_RUN = {
    "cpp": "a C++ fragment (no main; names such as cause_belief left free): the programs these "
           "fragments come from, examples/*.cpp, are compiled by every build",
    "c++": "a C++ fragment, as cpp",
    "cmake": "a fragment of another project's CMakeLists.txt: ctest install.find_package_consumer "
             "builds such a consumer against an installed tree",
    "json": "the contents of a file (docs/formats.md), not commands",
    "text": "output or a diagram, not commands",
    "": "output, a synopsis or a diagram (no language), not commands",
}
# Commands of a tour that are not run here, by document, each with its reason. Matched on the
# command without its trailing comment, spaces collapsed.
EXCLUDED = {
    "README.md": {
        "make demo": "the demo itself (5 minutes on 2 cores after the build); ctest "
                     "experiments.demo_tiny runs the demo at the tiny preset",
        "make test": "the test suite that runs this test",
        "PYTHONPATH=build/python /usr/bin/python3": "opens the interpreter that the python "
                     "block below is typed into: the runner runs python blocks with "
                     "PYTHONPATH=build/python and that interpreter",
        "cmake --install build --prefix /opt/fmeanet": "installs into a system folder; ctest "
                     "install.find_package_consumer installs into a temporary prefix",
    },
    "docs/python.md": {
        "cmake -S . -B build -DCMAKE_BUILD_TYPE=Release && cmake --build build -j2 --target "
        "fmeanet_python": "configures and builds the tree this test runs in",
        "cmake --install build --prefix /usr/local": "installs into a system folder; "
                     "tests/python/test_examples_install.py installs into a temporary prefix",
    },
}
# Repository folders the tour folder holds (copied), as in a checkout.
PROVIDED = ("examples",)


@dataclass
class Budget:
    subcommands: tuple   # the fmeanet subcommands whose budget the flag sets
    flag: str
    small: str           # a number: the test runs min(the value as written, small)
    what: str
    required: bool = False   # the command must show the flag (its default budget is long) ...
    unless: str = ""         # ... unless it shows this flag
    added: str = ""          # instead of `small`: words added after the value as written

    def rewrite(self, value):
        """The value the test runs with instead of `value`, or None to leave it."""
        if self.added:
            return None if value == "tiny" else value + self.added
        if value.isdigit() and int(value) > int(self.small):
            return self.small
        return None

    def describe(self):
        old, new = ("P", "P" + self.added) if self.added else ("N", self.small)
        return (f"fmeanet {'/'.join(self.subcommands)} {self.flag} {old} -> {self.flag} {new}"
                f"  ({self.what})")


# The small budgets of the test, printed at its start; the documents say so in one sentence
# near each tour.
STEPS = "3000"   # a training run trains whole iterations: one, in the tours' worlds
BUDGETS = [
    Budget(("train",), "--steps", STEPS, "agent-steps of a training run",
           required=True, unless="--resume"),
    Budget(("reproduce", "curves"), "--preset", "", "the preset's world and test episodes, "
           f"its training runs cut to {STEPS} agent-steps", required=True,
           added=f" --set total_agent_steps={STEPS}"),
    Budget(("reproduce", "curves"), "--seeds", "1", "training seeds", required=True),
    Budget(("eval", "policy-headroom", "frontier"), "--episodes-per-map", "1",
           "episodes per test map"),
    Budget(("eval",), "--deployment-rounds", "2", "deployment rounds"),
]


@dataclass
class Step:
    doc: str
    line: int          # first line of the command (or block) in the document
    block_line: int    # line of the block's opening fence
    kind: str          # "sh", "python" or "not-run"
    text: str          # the command or code as written
    run_text: str = ""   # as run (budgets applied)
    note: str = ""       # why it is not run, or the budgets applied
    needs: list = field(default_factory=list)   # layers it needs: "learn", "python"

    def where(self):
        return f"{self.doc}:{self.line}"


class TourError(Exception):
    pass


def split_comment(command):
    """(code, comment) of a shell command: the comment starts at a `#` that begins a word
    outside quotes."""
    quote = None
    i = 0
    while i < len(command):
        c = command[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 1
            elif c == quote:
                quote = None
        elif c == "\\":
            i += 1
        elif c in "'\"":
            quote = c
        elif c == "#" and (i == 0 or command[i - 1].isspace()):
            return command[:i].rstrip(), command[i:]
        i += 1
    return command.rstrip(), ""


def normalized(command):
    code = "\n".join(split_comment(line)[0] for line in command.split("\n"))
    return " ".join(code.replace("\\\n", " ").split())


def fmeanet_subcommands(code):
    try:
        words = shlex.split(code.replace("\\\n", " "))
    except ValueError:
        words = code.split()
    subs = []
    for i, word in enumerate(words[:-1]):
        if os.path.basename(word.strip("${}\"'")) == "fmeanet":
            subs.append(words[i + 1])
    return subs, words


def parse_blocks(path):
    """[(fence line, language, first content line, [content lines])] of a Markdown file."""
    blocks = []
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"^( {0,3})(`{3,}|~{3,})\s*([^\s`]*)", lines[i])
        if not m:
            i += 1
            continue
        indent, fence, language = len(m.group(1)), m.group(2), m.group(3).lower()
        start = i + 1
        body = []
        i += 1
        while i < len(lines):
            stripped = lines[i].strip()
            if stripped.startswith(fence[0] * len(fence)) and not stripped.strip(fence[0]):
                break
            line = lines[i]   # without the fence's indentation (a block in a list item)
            body.append(line[min(indent, len(line) - len(line.lstrip(" "))):])
            i += 1
        else:
            raise TourError(f"{path}: the block opened at line {start} is never closed")
        blocks.append((start, language, start + 1, body))
        i += 1
    return blocks


def bash_complete(text):
    """True when bash reads `text` as complete commands, False when it needs more lines."""
    r = subprocess.run(["bash", "-n"], input=text, capture_output=True, text=True)
    if r.returncode == 0:
        return True
    if "unexpected end of file" in r.stderr:
        return False
    raise TourError(r.stderr.strip())


def shell_commands(body, first_line):
    """[(line, command)]: the block's commands, comment-only and blank lines left out."""
    commands = []
    pending, pending_line = [], 0
    for offset, line in enumerate(body):
        if not pending and (not line.strip() or line.lstrip().startswith("#")):
            continue
        if not pending:
            pending_line = first_line + offset
        pending.append(line)
        text = "\n".join(pending)
        if line.endswith("\\"):
            continue
        try:
            done = bash_complete(text + "\n")
        except TourError as error:
            raise TourError(f"line {pending_line}: bash cannot read the command: {error}")
        if done:
            commands.append((pending_line, text))
            pending = []
    if pending:
        raise TourError(f"line {pending_line}: the command is not complete at the block's end")
    return commands


def apply_budgets(code, subs, words):
    """(code with the test's budgets, [applied rewrites]); TourError if a long command does
    not show its budget flag."""
    applied = []
    for b in BUDGETS:
        if not any(s in b.subcommands for s in subs):
            continue
        pattern = re.compile(r"(?<!\S)" + re.escape(b.flag) + r"(\s+|=)([^\s'\"]+)")
        if b.required and not pattern.search(code) and not (b.unless and b.unless in words):
            raise TourError(f"`fmeanet {'/'.join(b.subcommands)}` without {b.flag} runs its "
                            f"default budget, which takes long: show {b.flag} in the document "
                            f"so that the test can run it small ({b.describe()})")

        def repl(m, b=b):
            small = b.rewrite(m.group(2))
            if small is None:
                return m.group(0)
            applied.append(f"{b.flag} {m.group(2)} -> {b.flag} {small}")
            return f"{b.flag}{m.group(1)}{small}"
        code = pattern.sub(repl, code)
    return code, applied


def plan_document(source, doc, learn_subcommands):
    path = os.path.join(source, doc)
    steps = []
    excluded = dict(EXCLUDED.get(doc, {}))
    used = set()
    for fence_line, language, first, body in parse_blocks(path):
        if language in SHELL_LANGUAGES:
            try:
                commands = shell_commands(body, first)
            except TourError as error:
                raise TourError(f"{doc}:{str(error)}")
            for line, text in commands:
                step = Step(doc, line, fence_line, "sh", text)
                key = normalized(text)
                if key in excluded:
                    used.add(key)
                    step.kind, step.note = "not-run", "excluded: " + excluded[key]
                else:
                    code = split_comment(text)[0]
                    subs, words = fmeanet_subcommands(code)
                    try:
                        code, applied = apply_budgets(code, subs, words)
                    except TourError as error:
                        raise TourError(f"{step.where()}: {error}")
                    step.run_text = code + text[len(split_comment(text)[0]):]
                    step.note = "; ".join(applied)
                    if any(s in learn_subcommands for s in subs) or \
                            "--checkpoint" in words or "--resume" in words:
                        step.needs.append("learn")
                    if "PYTHONPATH=" in code and "python" in code:
                        step.needs.append("python")
                steps.append(step)
        elif language in PYTHON_LANGUAGES:
            code = "\n".join(body)
            step = Step(doc, first, fence_line, "python", code, run_text=code)
            step.needs.append("python")
            if re.search(r"fmeanet\.policy|fmeanet-learn|[\"']train[\"']", code):
                step.needs.append("learn")
            steps.append(step)
        elif language in NOT_RUN:
            steps.append(Step(doc, fence_line, fence_line, "not-run", "\n".join(body),
                              note=f"```{language} block: " + NOT_RUN[language]))
        else:
            raise TourError(f"{doc}:{fence_line}: a ```{language} block: the runner neither "
                            "runs nor skips this language; add it to SHELL_LANGUAGES, "
                            "PYTHON_LANGUAGES or NOT_RUN in tests/tour/run_tour.py")
    stale = set(excluded) - used
    if stale:
        raise TourError(f"{doc}: EXCLUDED entries of tests/tour/run_tour.py that match no "
                        f"command of the document (update them): {sorted(stale)}")
    return steps


def learn_subcommands_of(fmeanet):
    """fmeanet's subcommands that run fmeanet-learn, as its --help says."""
    out = subprocess.run([fmeanet, "--help"], capture_output=True, text=True).stdout
    subs = set()
    for line in out.split("\n"):
        m = re.match(r"^  ([a-z][a-z-]*)\s+(.*)$", line)
        if m and "fmeanet-learn" in m.group(2):
            subs.add(m.group(1))
    return subs


def first_line(text):
    lines = text.split("\n")
    return lines[0] + (" ..." if len(lines) > 1 else "")


class Session:
    """A long-lived interpreter that reads requests from one pipe and answers on another."""

    def __init__(self, argv, cwd, env):
        req_r, req_w = os.pipe()
        ans_r, ans_w = os.pipe()
        self.answer_fd = ans_w   # its number in the child (pass_fds keeps the numbers)
        self.proc = subprocess.Popen([a.format(req=req_r, ans=ans_w) for a in argv], cwd=cwd,
                                     env=env, pass_fds=(req_r, ans_w), stdin=subprocess.DEVNULL,
                                     start_new_session=True)
        os.close(req_r)
        os.close(ans_w)
        self.requests = os.fdopen(req_w, "w")
        self.answers = os.fdopen(ans_r, "r")

    def ask(self, text, timeout):
        """The answer line; None after `timeout` seconds (the session is killed), "" when the
        session ended without answering."""
        try:
            self.requests.write(text)
            self.requests.flush()
        except BrokenPipeError:
            return ""
        ready, _, _ = select.select([self.answers], [], [], timeout)
        if not ready:
            self.kill()
            return None
        return self.answers.readline()

    def kill(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)   # the session and what it started
        self.proc.wait()

    def close(self):
        try:
            self.requests.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.kill()


class Shell(Session):
    """One bash per document: each command, NUL-terminated on the request pipe, is evaluated in
    the same shell (variables and `cd` carry over); its exit status comes back as a line."""

    def __init__(self, cwd, env):
        super().__init__(["bash", "--noprofile", "--norc", "-c",
                          "set -o pipefail; "
                          "while IFS= read -r -d '' __tour_command <&{req}; do "
                          "eval \"$__tour_command\"; done"], cwd, env)

    def run(self, command, log, timeout):
        """The command's exit status, None on timeout, "" when bash ended."""
        answer = self.ask(f"{{ {command}\n}} </dev/null >>{shlex.quote(log)} 2>&1\n"
                          f"printf '%s\\n' \"$?\" >&{self.answer_fd}\n\0", timeout)
        return answer if not answer else int(answer)


def tail(path, n=40):
    try:
        with open(path, errors="replace") as f:
            lines = f.read().rstrip("\n").split("\n")
    except OSError:
        return ""
    return "\n".join("    | " + line for line in lines[-n:])


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--source", required=True, help="the source tree (documents, examples/)")
    p.add_argument("--build", required=True, help="the build tree (cli/fmeanet, python/)")
    p.add_argument("--python", default="/usr/bin/python3", help="the module's interpreter")
    p.add_argument("--learn", choices=("required", "absent", "auto"), default="auto",
                   help="fmeanet-learn (the LibTorch layers): required, absent or auto")
    p.add_argument("--python-module", choices=("required", "absent", "auto"), default="auto")
    p.add_argument("--timeout", type=float, default=600, help="seconds per command")
    p.add_argument("--dry-run", action="store_true", help="print the plan, run nothing")
    p.add_argument("--keep", action="store_true", help="keep the tour folders (they are kept "
                   "anyway when a command fails)")
    p.add_argument("--discard", action="store_true", help="remove them even when one fails")
    p.add_argument("docs", nargs="+", help="documents, relative to --source")
    a = p.parse_args()

    source, build = os.path.abspath(a.source), os.path.abspath(a.build)
    fmeanet = os.path.join(build, "cli", "fmeanet")
    learn_bin = os.path.join(build, "cli", "fmeanet-learn")
    module = os.path.join(build, "python", "fmeanet", "__init__.py")
    if not os.access(fmeanet, os.X_OK):
        print(f"run_tour: {fmeanet} is not built", file=sys.stderr)
        return 1
    have = {"learn": os.access(learn_bin, os.X_OK), "python": os.path.exists(module)}
    for layer, option, what in (("learn", a.learn, learn_bin), ("python", a.python_module,
                                                                 module)):
        if option == "required" and not have[layer]:
            print(f"run_tour: {what} is missing, but the build has that layer", file=sys.stderr)
            return 1
        if option == "absent":
            have[layer] = False
    layer_names = {"learn": "the LibTorch layers (fmeanet-learn)",
                   "python": "the Python module"}

    docs = [os.path.relpath(os.path.join(source, doc), source) for doc in a.docs]
    try:
        learn_subs = learn_subcommands_of(fmeanet)
        plans = [(doc, plan_document(source, doc, learn_subs)) for doc in docs]
    except TourError as error:
        print(f"run_tour: error: {error}", file=sys.stderr)
        return 1

    print("The tour runs with small budgets (the documents show these flags):")
    for b in BUDGETS:
        print("  " + b.describe())
    print(f"Each document runs in a fresh folder holding {', '.join(PROVIDED)} (copied from "
          f"{source}) and a link build -> {build}.")
    for layer, present in have.items():
        if not present:
            print(f"Not built: {layer_names[layer]}; the blocks that need it are skipped.")

    if a.dry_run:
        root = os.path.join(tempfile.gettempdir(), "fmeanet-tour-DRY-RUN")   # never made
    else:
        root = tempfile.mkdtemp(prefix="fmeanet-tour-")
    logs = os.path.join(root, "logs")
    if not a.dry_run:
        os.makedirs(logs)
    env = dict(os.environ)
    for var in ("RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT", "LOCAL_RANK"):
        env.pop(var, None)   # a stray data-parallel setting would change what train does
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    failures, skipped = [], []
    started = time.monotonic()
    count = 0
    for doc, steps in plans:
        work = os.path.join(root, re.sub(r"[^A-Za-z0-9.]+", "_", doc))
        if not a.dry_run:
            os.makedirs(work)
            os.symlink(build, os.path.join(work, "build"))
            for entry in PROVIDED:
                shutil.copytree(os.path.join(source, entry), os.path.join(work, entry),
                                symlinks=True)
        print(f"\n== {doc}" + ("" if a.dry_run else f" (in {work})"))
        shell = python = None
        doc_started = time.monotonic()
        try:
            for step in steps:
                label = f"{step.where():<22}"
                if step.kind == "not-run":
                    print(f"  skip        {label} {first_line(step.text)}\n"
                          f"              ({step.note})")
                    continue
                missing = [n for n in step.needs if not have[n]]
                if missing:
                    skipped.append((step, missing))
                    print(f"  SKIP        {label} {first_line(step.text)}\n"
                          f"              (needs {', '.join(layer_names[n] for n in missing)})")
                    continue
                shown = step.run_text if step.kind == "sh" else \
                    f"python block: {first_line(step.text)}"
                if a.dry_run:
                    print(f"  run         {label} {shown.replace(chr(10), chr(10) + ' ' * 36)}"
                          + (f"\n              (budget: {step.note})" if step.note else ""))
                    continue
                count += 1
                log = os.path.join(logs, f"{count:03d}-{re.sub(r'[^A-Za-z0-9]+', '_', doc)}"
                                         f"-{step.line}.log")
                t0 = time.monotonic()
                if step.kind == "sh":
                    if shell is None:
                        shell = Shell(work, env)
                    rc = shell.run(step.run_text, log, a.timeout)
                    ok = rc == 0
                    detail = {None: f"still running after {a.timeout:.0f} s (killed)",
                              "": "bash ended (exit?)"}.get(rc, f"exit status {rc}")
                    failed_line = step.line
                else:
                    if python is None:
                        penv = dict(env, PYTHONPATH=os.path.join(work, "build", "python"))
                        python = Session([a.python, "-u", os.path.join(HERE, "python_session.py"),
                                          "{req}", "{ans}"], work, penv)
                    request = {"file": os.path.join(source, doc), "line": step.line,
                               "code": step.run_text, "log": log}
                    answer = python.ask(json.dumps(request) + "\n", a.timeout)
                    reply = json.loads(answer) if answer else {
                        "ok": False, "line": step.line,
                        "error": f"still running after {a.timeout:.0f} s (killed)"
                                 if answer is None else "the interpreter ended"}
                    ok = reply["ok"]
                    detail = reply.get("error", "")
                    failed_line = reply.get("line", step.line)
                seconds = time.monotonic() - t0
                if ok:
                    budget = f"   [budget: {step.note}]" if step.note else ""
                    print(f"  ok {seconds:6.1f} s {label} {first_line(shown)}{budget}")
                    continue
                if step.kind == "sh":
                    what = step.text
                else:
                    lines = step.text.split("\n")
                    what = lines[min(max(failed_line - step.line, 0), len(lines) - 1)].strip()
                message = (f"{step.doc}:{failed_line}: in the ```{step.kind} block at line "
                           f"{step.block_line}: {detail}:\n    {what}")
                if step.note:
                    message += f"\n    (run with the test's budget: {step.note})"
                print(f"  FAIL {seconds:5.1f} s {label} {first_line(shown)}\n"
                      f"  FAIL {message}\n  last lines of its output ({log}):\n{tail(log)}")
                failures.append(message)
                print(f"  the rest of {doc} is not run (it builds on this command)")
                break
        finally:
            for session in (shell, python):
                if session is not None:
                    session.close()
        print(f"== {doc}: {time.monotonic() - doc_started:.1f} s")

    print(f"\ntour: {time.monotonic() - started:.1f} s in all")
    if a.dry_run:
        pass
    elif a.keep or (failures and not a.discard):
        print(f"tour folders kept in {root}")
    else:
        shutil.rmtree(root, ignore_errors=True)
    if failures:
        print(f"\n{len(failures)} document(s) failed:")
        for message in failures:
            print("  " + message.replace("\n", "\n  "))
        return 1
    if skipped:
        layers = sorted({n for _, needs in skipped for n in needs})
        print(f"\nSKIPPED: {len(skipped)} block(s) or command(s) need "
              f"{' and '.join(layer_names[n] for n in layers)}, not built; all else passed")
        return 77
    print("every block of the tour ran and passed" if not a.dry_run else "dry run: ran nothing")
    return 0


if __name__ == "__main__":
    sys.exit(main())
