#!/usr/bin/python3
"""Lists production functions longer than a limit (default 120 lines, issue 10's floor).

Usage: scripts/check_function_length.py [--max N] [--all] [ROOT]

Production code is the C++ (.cpp, .h, .hpp, .cc and nn's .inc kernels) under ROOT's core/,
mocap/, nn/, train/, infer/ and cli/ (not tests/, benchmarks/ or build folders). A function is a
brace body whose head (the text since the last ';', '{' or '}' outside parentheses) looks like a
definition: it has a parameter list and is neither a control statement (if, for, while, switch,
catch, ...), a type (class, struct, enum, union, namespace) nor an initialiser (an '=' outside
parentheses); or a lambda outside any function (a namespace-scope constant or a member's
default). Braces inside parentheses (braced default arguments) and a constructor's braced member
initialisers belong to the head. Lambdas and local classes inside a function count towards the
function that holds them. Its length runs from the first line of its head (template line and
signature; not a class's access label) to its closing brace. Comments, string and character
literals (raw strings too) and preprocessor lines are blanked first, so their braces do not
count. Before the tree, the scanner runs its own probes (one per shape of definition, and
initialisers that are not functions) and exits 2 if it misreads one, so the check cannot pass by
not seeing a kind of function.

Prints FILE:LINE: NAME: N lines for each function over the limit (every function with --all)
and exits 1 if there is any, 0 otherwise (2: the self-test failed).
"""
import os
import re
import sys

PRODUCTION_DIRS = ("core", "mocap", "nn", "train", "infer", "cli")
EXTENSIONS = (".cpp", ".h", ".hpp", ".cc", ".inc")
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


# The tail of a head that opens a lambda's body: a capture list after '=', '(', ',', '{' or the
# start, then optional parameters, specifiers and a trailing return type.
LAMBDA_TAIL = re.compile(r"(?:^|[=(,{]|\breturn)\s*\[[^\[\]]*\]\s*(?:\((?:[^()]|\([^()]*\))*\))?"
                         r"(?:\s*(?:mutable|constexpr|consteval|noexcept))*\s*(?:->\s*[\w:<>,\s*&]+)?\s*$")


def parameter_list_end(h):
    """Index just past the first balanced '(...)' of `h`, or -1."""
    k = h.find("(")
    if k < 0:
        return -1
    depth = 0
    for j in range(k, len(h)):
        depth += {"(": 1, ")": -1}.get(h[j], 0)
        if depth == 0:
            return j + 1
    return -1


def is_member_initialiser(head):
    """True if the '{' after `head` opens a member or base initialiser (`a_{x}`) of a
    constructor's initialiser list, not the constructor's body."""
    h = " ".join(head.split())
    end = parameter_list_end(h)
    if end < 0 or not h or not (h[-1].isalnum() or h[-1] in "_>"):
        return False
    colon = re.search(r"(?<!:):(?!:)", h[end:])
    return colon is not None and is_function_head(h[:end + colon.start()])


def functions(text):
    """Yields (start_line, end_line, name) of every outermost function body in `text`.

    A '{' inside parentheses (a braced default argument or argument) or in a constructor's
    initialiser list belongs to the head it stands in, so the function's head runs on past it; a
    lambda outside any function (a namespace-scope or member initialiser) is a function too."""
    b = blank(text)
    stack = []  # per open brace: None, "expr" (a brace within a head), or (start_line, name) for a function body
    head_start = 0
    parens = 0  # open '(' since the start of the text
    for k, ch in enumerate(b):
        if ch == "(":
            parens += 1
        elif ch == ")":
            parens = max(0, parens - 1)
        elif ch == "{":
            access = re.match(r"\s*(?:(?:public|private|protected)\s*:(?!:))+", b[head_start:k])
            if access:
                head_start += access.end()  # a class's access label is not part of the head
            head = b[head_start:k]
            inside = any(s is not None and s != "expr" for s in stack)
            offset = len(head) - len(head.lstrip())
            start = b.count("\n", 0, head_start + offset) + 1
            if not inside and LAMBDA_TAIL.search(" ".join(head.split())):
                name = re.findall(r"([A-Za-z_]\w*)\s*=", head)
                stack.append((start, (name[-1] if name else "") + " (lambda)"))
                head_start = k + 1
            elif not inside and (parens > 0 or is_member_initialiser(head)):
                stack.append("expr")  # the head goes on past this brace
            elif not inside and is_function_head(head):
                stack.append((start, function_name(head)))
                head_start = k + 1
            else:
                stack.append(None)
                head_start = k + 1
        elif ch == "}":
            if stack:
                top = stack.pop()
                if top == "expr":
                    continue
                if top is not None:
                    yield top[0], b.count("\n", 0, k) + 1, top[1]
            head_start = k + 1
        elif ch == ";":
            if not (stack and stack[-1] == "expr") and parens == 0:
                head_start = k + 1


# The probes self_test scans before the tree: each a shape of function definition with a body of
# BODY lines, so each must be found with its length (BODY + the lines its head takes beside the
# body: "head_lines"), and the non-functions must not be found at all.
PROBES = [
    ("plain", "int f(int x) {\n{body}\n}\n", 2),
    ("template", "template <class T, int N = 3>\nT f(T x) {\n{body}\n}\n", 3),
    ("braced default argument", "void f(Options o = {}, std::array<int, 2> a = {1, 2}) {\n{body}\n}\n", 2),
    ("constructor with braced initialisers", "Foo::Foo(int a)\n    : a_{a},\n      b_{2} {\n{body}\n}\n", 4),
    ("constructor with parenthesised initialisers", "Foo::Foo(int a) : a_(a), b_(2) {\n{body}\n}\n", 2),
    ("member in a class", "class A {\n public:\n  A() : a_{1} {\n{body}\n  }\n  int a_;\n};\n", 2),
    ("member in an aligned struct with a base", "struct alignas(64) A : B {\n  void f() {\n{body}\n  }\n};\n", 2),
    ("namespace-scope lambda", "const auto kF = [](int x) -> int {\n{body}\n};\n", 2),
    ("immediately invoked lambda", "const Table kT = [] {\n{body}\n}();\n", 2),
    ("trailing return type", "auto f(int x) -> std::vector<int> {\n{body}\n}\n", 2),
    ("function-try-block", "void f() try {\n{body}\n} catch (...) {\n}\n", 2),
    ("inside extern C", "extern \"C\" {\nint f(void) {\n{body}\n}\n}\n", 2),
    ("braces in comments and strings", "void f() {  // {\n  const char* s = \"}\";\n{body}\n}\n", 3),
]
NOT_FUNCTION_PROBES = [
    "const int kTable[] = {\n{body}\n};\n",
    "enum class E : int {\n{body}\n};\n",
    "namespace n {\n{body}\n}\n",
    "std::int64_t integer(std::int64_t max = std::int64_t{1} << 62);\n{body}\n",
]


def self_test():
    """The scanner's own probes (so the check cannot pass by not seeing a kind of function):
    returns a list of what it got wrong."""
    body_lines = 7
    body = "\n".join(["  x = y + 1;"] * body_lines)
    wrong = []
    for what, shape, head_lines in PROBES:
        got = list(functions(shape.replace("{body}", body)))
        want = body_lines + head_lines
        if len(got) != 1 or got[0][1] - got[0][0] + 1 != want:
            wrong.append(f"{what}: expected one function of {want} lines, found {got}")
    for shape in NOT_FUNCTION_PROBES:
        got = list(functions(shape.replace("{body}", "  1,")))
        if got:
            wrong.append(f"{shape.splitlines()[0]!r}: expected no function, found {got}")
    return wrong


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
    wrong = self_test()
    if wrong:
        for w in wrong:
            print(f"check_function_length: self-test: {w}", file=sys.stderr)
        return 2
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
