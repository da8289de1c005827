"""One Python session of the tour (run_tour.py starts one per document).

The python blocks of a document are typed, in order, into one interpreter: they share one
namespace, as they would in the session the document opens (`PYTHONPATH=build/python
/usr/bin/python3`). Protocol: run_tour.py writes one JSON line per block on the file descriptor
argv[1], {"file": DOC_PATH, "line": FIRST_LINE, "code": TEXT, "log": LOG_PATH}; the block runs
with its output (file descriptors 1 and 2, so C++ output too) appended to LOG_PATH, compiled with
the document as its file name and its own line numbers, so that a traceback quotes the
document's lines. The answer, one JSON line on argv[2]: {"ok": true} or {"ok": false, "line":
the document line that raised, "error": "Type: message"}.
"""
import json
import os
import sys
import traceback


def run_block(request, namespace):
    log = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    saved = os.dup(1), os.dup(2)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(log, 1)
    os.dup2(log, 2)
    os.close(log)
    try:
        code = compile("\n" * (request["line"] - 1) + request["code"], request["file"], "exec")
        exec(code, namespace)
        return {"ok": True}
    except BaseException as error:  # SystemExit too: a block that exits has failed
        traceback.print_exc()
        line = request["line"]
        for frame in traceback.extract_tb(error.__traceback__):
            if frame.filename == request["file"]:
                line = frame.lineno
        if isinstance(error, SyntaxError) and error.filename == request["file"] and error.lineno:
            line = error.lineno
        return {"ok": False, "line": line, "error": f"{type(error).__name__}: {error}"}
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


def main():
    requests = os.fdopen(int(sys.argv[1]), "r")
    answers = os.fdopen(int(sys.argv[2]), "w")
    namespace = {"__name__": "__main__"}
    for text in requests:
        answers.write(json.dumps(run_block(json.loads(text), namespace)) + "\n")
        answers.flush()


if __name__ == "__main__":
    main()
