#!/usr/bin/env python3
"""Fails when a C++ function body runs over a line limit or a file over a size.

Usage: check-function-size.py [--max-lines 80] [--max-file-lines 600] FILE...

A function is a brace block whose opening follows a parameter list `(...)`
(with optional qualifiers, a trailing return type or a constructor's
initializer list) outside any other function; control statements, lambdas
and class bodies are not functions. Its length is counted as clang-tidy's
readability-function-size LineThreshold counts it: the lines of the body,
from the line after the opening brace to the line of the closing one. Code
is expected in the checked-in .clang-format style (CI checks that first).
Nested lambdas count toward the function they are in.
"""
import argparse
import re
import sys

CONTROL = {"if", "for", "while", "switch", "catch", "return", "sizeof",
           "decltype", "alignof", "static_assert", "defined"}


def strip(text):
    """Blanks comments, string and char literals, keeping newlines."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c == 'R' and text.startswith('R"', i):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if not m:
                out.append(c)
                i += 1
                continue
            end = ")" + m.group(1) + '"'
            j = text.find(end, i + m.end())
            j = n if j < 0 else j + len(end)
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c in "\"'":
            if c == "'" and i > 0 and (text[i - 1].isalnum()):
                out.append(c)  # digit separator 1'000
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(c + " " * (j - i - 2) + c if j - i >= 2 else c)
            i = j
        elif c == "#" and (i == 0 or text[i - 1] == "\n"):
            j = i
            while True:  # preprocessor line with continuations
                k = text.find("\n", j)
                if k < 0:
                    k = n
                    break
                if text[k - 1] == "\\":
                    j = k + 1
                    continue
                break
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:k]))
            i = k
        else:
            out.append(c)
            i += 1
    return "".join(out)


def is_function_head(head):
    """head: the code between the previous ; { } and this {."""
    h = head.strip()
    if not h or ")" not in h:
        return False
    if re.search(r"\b(class|struct|union|enum|namespace)\b[^()]*$", h):
        return False
    # Drop a constructor initializer list: ") : a_(x), b_(y)".
    # Find the parameter list: the last top-level (...) before qualifiers.
    tail = re.sub(r"\s*(const|override|final|noexcept(\s*\([^)]*\))?|"
                  r"mutable|&&|&|->\s*[\w:<>,\s\*&]+)\s*$", "", h)
    # If it ends with ')', find the matching '(' and the word before it.
    depth = 0
    idx = None
    for k in range(len(h) - 1, -1, -1):
        ch = h[k]
        if ch == ")":
            depth += 1
        elif ch == "(":
            depth -= 1
            if depth == 0:
                idx = k
                before = h[:k].rstrip()
                m = re.search(r"([\w:~<>]+|\])\s*$", before)
                if m is None:
                    return False
                word = m.group(1)
                if word == "]" or word.split("::")[-1] in CONTROL:
                    return False
                if word.endswith(">") and "operator" not in before:
                    pass
                # Lambda: "...] (" or "[&](" handled above; "= [..](..) {"
                if re.search(r"\]\s*$", before):
                    return False
                # Initializer-list constructor: keep looking left past ":".
                mm = re.search(r"\)\s*:\s*[^;{}]*$", h[:k])
                if mm and not re.search(r"::\s*$", before):
                    continue
                return True
    return False


def functions(code):
    """Yields (name_line, open_line, close_line) of outermost functions."""
    stack = []  # (kind, open_line)
    head_start = 0
    line = 1
    fn_depth = None
    for i, ch in enumerate(code):
        if ch == "\n":
            line += 1
        elif ch == "{":
            head = code[head_start:i]
            if fn_depth is None and is_function_head(head):
                fn_depth = len(stack)
                start_line = line - head.rstrip().count("\n") if False else line
                stack.append(("fn", line, head))
            else:
                stack.append(("block", line, None))
            head_start = i + 1
        elif ch == "}":
            if stack:
                kind, open_line, head = stack.pop()
                if kind == "fn" and fn_depth == len(stack):
                    fn_depth = None
                    name = head.strip().split("(")[0].split()[-1:] or ["?"]
                    yield name[0], open_line, line
            head_start = i + 1
        elif ch == ";":
            head_start = i + 1


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--max-lines", type=int, default=80)
    p.add_argument("--max-file-lines", type=int, default=600)
    p.add_argument("files", nargs="+")
    a = p.parse_args()
    bad = 0
    for f in a.files:
        text = open(f, encoding="utf-8", errors="replace").read()
        n = text.count("\n")
        if a.max_file_lines and n > a.max_file_lines:
            print(f"{f}: {n} lines (limit {a.max_file_lines})")
            bad += 1
        for name, open_line, close_line in functions(strip(text)):
            length = close_line - open_line
            if length > a.max_lines:
                print(f"{f}:{open_line}: {name}: {length} lines "
                      f"(limit {a.max_lines})")
                bad += 1
    if bad:
        print(f"{bad} over the limits", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
