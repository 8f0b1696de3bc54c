#!/usr/bin/env python3
"""Lists C++ functions longer than a limit (default 100 lines).

A function's length counts the lines from the start of its signature to its
closing brace. The scan strips comments, string and character literals
(raw strings included) and preprocessor lines, then matches braces: a brace
whose preceding text (since the last `;`, `{` or `}`) ends in a parameter
list, optionally followed by qualifiers, a trailing return type or a
constructor's initialiser list, opens a function body; lambdas and blocks
inside a body count towards the enclosing function. Namespace, class and
enum bodies are descended into, so member functions defined in a class are
found too. It is a scanner, not a parser: macros that expand to a function
head (TEST(...) in tests) are reported under the macro's name.

  usage: scripts/long_functions.py [--limit N] [--check] [PATH ...]
         (PATH defaults to the product directories; --check exits 1 if any
         function is over the limit)
"""
import argparse
import os
import re
import sys

PRODUCT_DIRS = ["app", "bench", "core", "datasets", "eval", "experiment", "hw", "reports"]
EXTENSIONS = (".cc", ".cpp", ".h", ".hpp")
CONTROL = {"if", "for", "while", "switch", "catch", "do", "else", "try", "return"}
INIT = "<initialiser>"
QUALIFIERS = {"const", "noexcept", "override", "final", "volatile", "mutable", "try"}


def strip(text):
    """Returns text with comments, literals and preprocessor lines blanked,
    newlines kept so that offsets map to the same lines."""
    out = []
    i, n = 0, len(text)
    line_start = True
    while i < n:
        c = text[i]
        if line_start and c == "#":
            # Preprocessor line, with backslash continuations.
            while i < n and text[i] != "\n":
                if text[i] == "\\" and i + 1 < n and text[i + 1] == "\n":
                    out.append(" \n")
                    i += 2
                    continue
                out.append(" ")
                i += 1
            continue
        if c == "\n":
            out.append(c)
            line_start = True
            i += 1
            continue
        if c in " \t":
            out.append(c)
            i += 1
            continue
        line_start = False
        if text.startswith("//", i):
            while i < n and text[i] != "\n":
                out.append(" ")
                i += 1
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
            continue
        m = re.match(r'(?:u8|u|U|L)?R"([^()\\ ]{0,16})\(', text[i:i + 24])
        if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            end = text.find(")" + m.group(1) + '"', i + m.end())
            end = n if end < 0 else end + len(m.group(1)) + 2
            out.append('""' + re.sub(r"[^\n]", " ", text[i + 2:end]))
            i = end
            continue
        if c in "\"'":
            # A digit separator (1'000) is not a character literal.
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum():
                out.append(" ")
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(c + " " * (j - i - 2) + c if j - i >= 2 else c)
            i = j
            continue
        out.append(c)
        i += 1
    return "".join(out)


def function_name(head):
    """The name before the parameter list of a function head, or None."""
    head = " ".join(head.split())
    if not head or "(" not in head:
        return None
    first = re.match(r"[A-Za-z_]\w*", head)
    if first and first.group(0) in CONTROL:
        return None
    # Cut a constructor's initialiser list: ") : member(...)" .
    depth = 0
    cut = len(head)
    for k, ch in enumerate(head):
        if ch in "([<":
            depth += 1
        elif ch in ")]>":
            depth -= 1
        elif (ch == ":" and depth == 0 and head[k - 1:k + 1] != "::"
              and head[k:k + 2] != "::" and head[:k].rstrip().endswith(")")):
            cut = k
            break
    if cut < len(head) and not head.rstrip().endswith((")", "}")):
        return INIT  # a brace initialiser inside a constructor's initialiser list
    sig = head[:cut].rstrip()
    # Strip qualifiers and a trailing return type after the parameter list.
    sig = re.sub(r"->[^()]*$", "", sig).rstrip()
    while True:
        m = re.search(r"\b(\w+)\s*$", sig)
        if m and m.group(1) in QUALIFIERS:
            sig = sig[:m.start()].rstrip()
            continue
        m = re.search(r"\b(noexcept|requires)\s*\([^()]*\)\s*$", sig)
        if m:
            sig = sig[:m.start()].rstrip()
            continue
        break
    sig = re.sub(r"\[\[[^\]]*\]\]\s*$", "", sig).rstrip()
    if not sig.endswith(")"):
        return None
    # Find the matching "(" of the parameter list.
    depth = 0
    for k in range(len(sig) - 1, -1, -1):
        if sig[k] == ")":
            depth += 1
        elif sig[k] == "(":
            depth -= 1
            if depth == 0:
                before = sig[:k].rstrip()
                break
    else:
        return None
    if before.endswith("]") or "=" in re.sub(r"operator\s*\S+", "", before.split("(")[0]):
        return None  # a lambda or an initialiser
    m = re.search(r"((?:[\w~]+\s*(?:<[^<>]*>)?\s*::\s*)*(?:operator\s*[^\s(]+|~?\w+))\s*$", before)
    if not m:
        return None
    name = re.sub(r"\s+", "", m.group(1))
    if name in CONTROL:
        return None
    return name


def scan(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        text = strip(f.read())
    results = []
    stack = []  # per open brace: ("func", name, start_line) or ("other",)
    head_start = 0
    line_of = lambda pos: text.count("\n", 0, pos) + 1
    i = 0
    in_func = 0
    for i, c in enumerate(text):
        if c == "{":
            if in_func:
                stack.append(("inner",))
                in_func += 1
            else:
                head = text[head_start:i]
                name = function_name(head)
                if name == INIT:
                    stack.append(("init",))
                    continue  # the head goes on after the initialiser
                if name and not re.match(r"\s*(namespace|class|struct|union|enum)\b", head):
                    first = len(head) - len(head.lstrip())
                    stack.append(("func", name, line_of(head_start + first)))
                    in_func = 1
                else:
                    stack.append(("other",))
            head_start = i + 1
        elif c == "}":
            if stack:
                top = stack.pop()
                if top[0] == "func":
                    in_func = 0
                    results.append((top[1], top[2], line_of(i) - top[2] + 1))
                elif top[0] == "inner":
                    in_func -= 1
                elif top[0] == "init":
                    continue
            head_start = i + 1
        elif c == ";":
            if not in_func:
                head_start = i + 1
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--limit", type=int, default=100)
    parser.add_argument("--check", action="store_true")
    parser.add_argument("paths", nargs="*")
    args = parser.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    paths = args.paths or [os.path.join(root, d) for d in PRODUCT_DIRS]
    files = []
    for p in paths:
        if os.path.isfile(p):
            files.append(p)
        for dirpath, _, names in os.walk(p):
            files += [os.path.join(dirpath, x) for x in names if x.endswith(EXTENSIONS)]
    found = []
    for path in sorted(set(files)):
        for name, line, length in scan(path):
            if length > args.limit:
                found.append((length, os.path.relpath(path, root), line, name))
    for length, path, line, name in sorted(found, reverse=True):
        print(f"{length:5d}  {path}:{line}  {name}")
    if args.check and found:
        sys.exit(1)


if __name__ == "__main__":
    main()
