#!/usr/bin/python3
"""Lists production functions longer than a limit (default 120 lines, issue 10's floor).

Usage: scripts/check_function_length.py [--max N] [--all] [ROOT]

Production code is the C++ under ROOT's core/, mocap/, nn/, train/, infer/ and cli/ (not tests/,
benchmarks/ or build folders). A function is a brace body whose head (the text since the last
';', '{' or '}') looks like a definition: it has a parameter list and is neither a control
statement (if, for, while, switch, catch, ...), a type (class, struct, enum, union,
namespace) nor an initialiser (an '=' outside parentheses). Lambdas and local classes count
towards the function that holds them. Its length runs from the first line of its head
(template line and signature) to its closing brace. Comments, string and character literals
(raw strings too) and preprocessor lines are blanked first, so their braces do not count.

Prints FILE:LINE: NAME: N lines for each function over the limit (every function with --all)
and exits 1 if there is any, 0 otherwise.
"""
import os
import re
import sys

PRODUCTION_DIRS = ("core", "mocap", "nn", "train", "infer", "cli")
EXTENSIONS = (".cpp", ".h", ".hpp", ".cc")
NOT_FUNCTIONS = {"if", "for", "while", "switch", "catch", "do", "else", "try", "namespace", "class", "struct", "enum",
                 "union", "return", "case", "default", "extern", "typedef", "using", "static_assert", "requires",
                 "throw", "co_return", "new", "delete", "sizeof", "alignof", "decltype"}


def blank(text):
    """`text` with comments, literals and preprocessor lines replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    line_start = True
    while i < n:
        c = text[i]
        if line_start and c == "#":
            # A preprocessor line, with its continuations.
            while i < n and text[i] != "\n":
                if text[i] == "\\" and i + 1 < n and text[i + 1] == "\n":
                    out.append(" \n")
                    i += 2
                    continue
                out.append(" ")
                i += 1
            continue
        if c == "/" and text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
            continue
        if c == "/" and text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
            continue
        m = re.match(r'(?:u8|u|U|L)?R"([^ ()\\\t\n]{0,16})\(', text[i:i + 24])
        if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            end = text.find(")" + m.group(1) + '"', i + m.end())
            end = n if end < 0 else end + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:end]))
            i = end
            continue
        if c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum():
                out.append(" ")  # a digit separator (1'000'000)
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
        line_start = c == "\n" or (line_start and c in " \t")
        i += 1
    return "".join(out)


def strip_template_prefix(h):
    """`h` without leading `template <...>` clauses (their default arguments hold '=')."""
    while h.startswith("template"):
        k = h.find("<")
        if k < 0:
            return h
        depth = 0
        for j in range(k, len(h)):
            depth += {"<": 1, ">": -1}.get(h[j], 0)
            if depth == 0:
                h = h[j + 1:].lstrip()
                break
        else:
            return h
    return h


def is_function_head(head):
    h = re.sub(r"^(\[\[[^\]]*\]\]\s*)+", "", " ".join(head.split()))  # [[noreturn]] and the like
    h = strip_template_prefix(h)
    if "(" not in h or h[-1] in "(,=[{<?:|&+-*/%!":
        return False  # a braced argument or initialiser inside an expression
    first = re.match(r"[A-Za-z_]\w*", h)
    if first and first.group(0) in NOT_FUNCTIONS:
        return False
    if h.startswith("[") or h.startswith("<"):
        return False  # a lambda or something else without a name
    depth = 0
    for k, ch in enumerate(h):
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif ch == "=" and depth == 0:
            prev = h[k - 1] if k > 0 else ""
            nxt = h[k + 1] if k + 1 < len(h) else ""
            if prev not in "=!<>" and nxt != "=" and not h[:k].rstrip().endswith("operator"):
                return False
    if re.search(r"\bclass\b|\bstruct\b|\benum\b|\bunion\b|\bnamespace\b", h.split("(")[0]):
        return False
    return True


def function_name(head):
    h = re.sub(r"^(\[\[[^\]]*\]\]\s*)+", "", " ".join(head.split()))
    m = re.search(r"((?:[\w:~]+::)?(?:operator\s*\S+?|~?[\w]+))\s*\(", h)
    return m.group(1) if m else h[:40]


def functions(text):
    """Yields (start_line, end_line, name) of every outermost function body in `text`."""
    b = blank(text)
    stack = []  # per open brace: None, or (start_line, name) for a function body
    head_start = 0
    line = 1
    line_at = [0]
    for k, ch in enumerate(b):
        if ch == "\n":
            line += 1
            line_at.append(k + 1)
        elif ch == "{":
            head = b[head_start:k]
            inside = any(s is not None for s in stack)
            if not inside and is_function_head(head):
                offset = len(head) - len(head.lstrip())
                start = b.count("\n", 0, head_start + offset) + 1
                stack.append((start, function_name(head)))
            else:
                stack.append(None)
            head_start = k + 1
        elif ch == "}":
            if stack:
                top = stack.pop()
                if top is not None:
                    yield top[0], line, top[1]
            head_start = k + 1
        elif ch == ";":
            head_start = k + 1


def main(argv):
    limit = 120
    show_all = False
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    args = list(argv)
    while args:
        a = args.pop(0)
        if a == "--max":
            limit = int(args.pop(0))
        elif a == "--all":
            show_all = True
        elif a in ("-h", "--help"):
            print(__doc__)
            return 0
        else:
            root = a
    over = 0
    count, longest = 0, (0, "")
    for d in PRODUCTION_DIRS:
        for folder, dirs, files in os.walk(os.path.join(root, d)):
            dirs[:] = sorted(x for x in dirs if x not in ("node_modules", "build") and not x.startswith("."))
            for f in sorted(files):
                if not f.endswith(EXTENSIONS):
                    continue
                path = os.path.join(folder, f)
                with open(path, encoding="utf-8", errors="replace") as fh:
                    text = fh.read()
                rel = os.path.relpath(path, root)
                for start, end, name in functions(text):
                    length = end - start + 1
                    count += 1
                    longest = max(longest, (length, f"{rel}:{start}: {name}"))
                    if length > limit or show_all:
                        print(f"{rel}:{start}: {name}: {length} lines")
                    if length > limit:
                        over += 1
    if over:
        print(f"check_function_length: {over} production function(s) over {limit} lines", file=sys.stderr)
        return 1
    print(f"check_function_length: {count} production functions, none over {limit} lines (longest: {longest[1]}, {longest[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
