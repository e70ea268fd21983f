"""Sphinx extension: render the package's plain-text docstrings as reStructuredText without surprises.

The docstrings are written to be read with ``help()``: equations in plain text (``|U_g - U_p|``,
``kappa*``, ``2 * x``) and indented formula blocks after a line of prose.  reStructuredText would read
``|...|`` as a substitution, a lone ``*`` as the start of emphasis and an indented line as a block quote
or a definition list.  This hook (``autodoc-process-docstring``) escapes ``|`` and unpaired ``*`` outside
inline literals and roles, and turns every block indented deeper than the text before it into a literal
block, so formulas keep their layout.  Roles (``:class:`...```), ``literals`` and ``::`` blocks pass
unchanged.
"""
import re

PROTECTED = re.compile(r"``[^`]+?``|:[\w:.-]+:`[^`]*`|`[^`]+`_{0,2}"
                       r"|(?<![\w*\\])\*\*?[^\s*](?:[^*]*?[^\s*])?\*\*?(?![\w*])")
LIST_ITEM = re.compile(r"(\s*)([-*+]|\d+[.)]|\(\d+\))\s+")
DIRECTIVE = re.compile(r"\s*(\.\. |:\w[\w ]*:)")


def escape(text, keep=()):
    """Escape | and unpaired * in text (one paragraph: inline literals may span lines), outside protected spans
    and outside the character ranges ``keep`` (list markers)."""
    spans = sorted([m.span() for m in PROTECTED.finditer(text)] + list(keep))
    out, last = [], 0
    for start, end in spans:
        if start < last:
            continue
        out.append(_escape_plain(text[last:start]))
        out.append(text[start:end])
        last = end
    out.append(_escape_plain(text[last:]))
    return "".join(out)


def _escape_plain(s):
    return s.replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*")


def _escape_runs(lines, plain):
    """Escape each run of consecutive plain lines as one paragraph."""
    out, i = [], 0
    while i < len(lines):
        if not plain[i]:
            out.append(lines[i])
            i += 1
            continue
        j = i
        while j < len(lines) and plain[j]:
            j += 1
        keep, pos = [], 0
        for line in lines[i:j]:
            m = LIST_ITEM.match(line)
            if m:
                keep.append((pos, pos + m.end()))
            pos += len(line) + 1
        out += escape("\n".join(lines[i:j]), keep).split("\n")
        i = j
    return out


def _indent(line):
    return len(line) - len(line.lstrip())


def _text_indent(line):
    """Where the text of a line starts: after a list marker for list items."""
    m = LIST_ITEM.match(line)
    return m.end() if m else _indent(line)


def convert(lines):
    """The docstring lines with deeper-indented blocks as literal blocks, blank lines around lists, and plain
    text escaped."""
    out = []
    i, n = 0, len(lines)
    base = None          # text indent of the last paragraph line outside a literal block
    list_indent = None   # marker indent of the list being read
    plain = []           # indices in out of prose lines (escaped at the end)
    while i < n:
        line = lines[i]
        if not line.strip():
            out.append(line)
            i += 1
            continue
        ind = _indent(line)
        item = LIST_ITEM.match(line) and not (base is not None and ind > base)
        if item and list_indent != ind and out and out[-1].strip():
            out.append("")           # a list needs a blank line before it
        elif not item and list_indent is not None and ind <= list_indent and out and out[-1].strip():
            out.append("")           # and after it
        if item:
            list_indent = ind
        elif list_indent is not None and ind <= list_indent:
            list_indent = None
        if base is not None and ind > base:
            prev = next((x for x in reversed(out) if x.strip()), "")
            literal = prev.rstrip().endswith("::") or DIRECTIVE.match(prev)
            block = []
            while i < n and (not lines[i].strip() or _indent(lines[i]) > base):
                block.append(lines[i])
                i += 1
            while block and not block[-1].strip():
                block.pop()
            if not literal:
                if out and out[-1].strip():
                    out.append("")
                out += [" " * base + "::", ""]
            elif out and out[-1].strip():
                out.append("")
            out += block + [""]
            continue
        out.append(line)
        plain.append(len(out) - 1)
        base = _text_indent(line)
        i += 1
    marks = set(k for k in plain if not DIRECTIVE.match(out[k]))
    return _escape_runs(out, [k in marks for k in range(len(out))])


RELATIVE_MODULE = re.compile(r":mod:`\.(\w+)`")


def absolute_module_refs(lines, package):
    """:mod:`.x` in a package's docstring means the submodule package.x (also when the line is shown elsewhere,
    e.g. in the parent's autosummary table, where a relative name can be ambiguous)."""
    return [RELATIVE_MODULE.sub(lambda m: f":mod:`~{package}.{m.group(1)}`", line) for line in lines]


def process(app, what, name, obj, options, lines):
    if what == "module" and hasattr(obj, "__path__"):
        lines[:] = absolute_module_refs(lines, name)
    lines[:] = convert(list(lines))


def setup(app):
    app.connect("autodoc-process-docstring", process)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
