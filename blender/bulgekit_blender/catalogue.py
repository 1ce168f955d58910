"""Reads a project's `misc_data/bulge_types` with the rules of docs/format.md.

No Blender import here: the module runs in any Python 3 (tests/blender/catalogue_check.py
compares it with `bulge list --json` outside Blender too). `read_catalogue(data)` takes the
file's bytes and returns a `ReadResult`: the accepted definitions (duplicate codes already
replaced), the skipped ones and every diagnostic, in text order, with the messages, lines and
columns `bulge check` gives.
"""

import math
import os
import re
from dataclasses import dataclass, field
from typing import List, Optional

MAX_CODE = 2147483647
MAX_ANGLE = 360
MAX_NAME_LENGTH = 255
SHOWN_BYTES = 40
QUOTED_CHARACTERS = 80
WARNINGS_OF_A_KIND = 100

_SPACES = b" \t\r\n"
_BOM = b"\xef\xbb\xbf"
# A decimal number as C's strtod reads it, less a leading '+' (docs/format.md, "Numbers").
_DECIMAL = re.compile(rb"-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?\Z")
# The spellings of nan and infinity std::from_chars accepts, which are not finite numbers.
_SPECIAL = re.compile(rb"-?(?:nan(?:\([0-9A-Za-z_]*\))?|inf|infinity)\Z", re.IGNORECASE)
_INTEGER = re.compile(rb"-?[0-9]+\Z")


@dataclass
class Keypoint:
    p: float
    x: float
    y: float


@dataclass
class Section:
    angle: int
    keypoints: List[Keypoint]


@dataclass
class Definition:
    name: str
    code: int
    sections: List[Section]
    line: int = 0


@dataclass
class Diagnostic:
    severity: str  # "error" or "warning"
    line: int
    column: int
    offset: int
    message: str
    bulge: Optional[str] = None
    code: Optional[int] = None

    def text(self, file_name="bulge_types"):
        return "%s:%d:%d: %s: %s" % (file_name, self.line, self.column, self.severity,
                                     self.message)


@dataclass
class Skipped:
    reason: Diagnostic
    text: str


@dataclass
class ReadResult:
    definitions: List[Definition] = field(default_factory=list)
    skipped: List[Skipped] = field(default_factory=list)
    diagnostics: List[Diagnostic] = field(default_factory=list)

    def find(self, code):
        for definition in self.definitions:
            if definition.code == code:
                return definition
        return None


def show_text(token):
    """A token as a message quotes it: 40 bytes at most, escapes counted, 80 characters."""
    out = "'"
    i = 0
    while i < len(token) and i < SHOWN_BYTES:
        byte = token[i]
        printable = 32 <= byte <= 126
        width = 1 if printable else 4
        if len(out) - 1 + width > QUOTED_CHARACTERS:
            break
        out += chr(byte) if printable else "\\x%02X" % byte
        i += 1
    if i < len(token):
        out += "..."
    return out + "'"


def _shortened(digits):
    text = digits.decode("ascii")
    return text if len(text) <= SHOWN_BYTES else text[:SHOWN_BYTES] + "..."


def _shown_name(name):
    return name if len(name) <= QUOTED_CHARACTERS else name[:QUOTED_CHARACTERS - 3] + "..."


def _show_number(value):
    # fmt's "{}" of a double: the shortest form that reads back, without Python's ".0".
    text = repr(value)
    return text[:-2] if text.endswith(".0") else text


def parse_double(token):
    """(value, status) as std::from_chars reads the whole token: status is "ok", "range"
    (overflow, or a nonzero number that underflows to zero) or "bad"; nan and infinity read
    as "ok" with a value that is not finite."""
    if _SPECIAL.match(token):
        negative = token.startswith(b"-")
        body = token.lstrip(b"-").lower()
        value = float("nan") if body.startswith(b"nan") else float("inf")
        return (-value if negative else value), "ok"
    if not _DECIMAL.match(token):
        return None, "bad"
    value = float(token)
    if math.isinf(value):
        return None, "range"
    if value == 0.0:
        mantissa = token.split(b"e")[0].split(b"E")[0]
        if any(c in b"123456789" for c in mantissa):
            return None, "range"
    return value, "ok"


def parse_integer(token):
    """(value, status) as std::from_chars<int64_t> reads the whole token."""
    if not _INTEGER.match(token):
        return None, "bad"
    value = int(token)
    if value < -(2 ** 63) or value >= 2 ** 63:
        return None, "range"
    return value, "ok"


def looks_numeric(token):
    if token.text == b"" or token.quoted:
        return False
    c = token.text[:1]
    if c in b"0123456789-+.":
        return True
    return parse_double(token.text)[1] == "ok"


def check_name(name):
    if not name:
        return "bulge name is empty; a name needs 1 to 255 characters"
    if len(name) > MAX_NAME_LENGTH:
        return "bulge name is %d characters long; at most %d are allowed" % (len(name),
                                                                             MAX_NAME_LENGTH)
    for byte in name:
        if byte < 32 or byte > 126:
            if byte == 9:
                what = "a tab"
            elif byte == 127:
                what = "byte 127 (DEL)"
            else:
                what = "byte %d" % byte
            return "bulge name contains %s; names use ASCII 32 to 126" % what
    return None


def check_code(code):
    if code < 0 or code > MAX_CODE:
        return "bulge code %d is out of range; a code is an integer from 0 to %d" % (code,
                                                                                   MAX_CODE)
    return None


def check_angle(angle):
    if angle < 0 or angle > MAX_ANGLE:
        return "angle %d is out of range; an angle is an integer from 0 to 360" % angle
    return None


def check_keypoint_p(p, previous):
    if not (0.0 <= p <= 1.0):
        return ("keypoint p = %s is outside [0, 1] (0 is the joint, 1 the child joint)"
                % _show_number(p))
    if previous is not None and p < previous:
        return ("keypoint p = %s is less than the p = %s before it; p must not decrease"
                % (_show_number(p), _show_number(previous)))
    return None


def check_section_angle(angle, earlier):
    for seen in earlier:
        if seen == angle:
            return "angle %d appears twice in one bulge" % angle
        if (seen == 0 and angle == 360) or (seen == 360 and angle == 0):
            return ("angles 0 and 360 name the same place around the bone; a bulge may hold "
                    "only one")
    return None


class _Token:
    __slots__ = ("text", "offset", "line", "line_start", "quoted", "unterminated")

    def __init__(self, text, offset, line, line_start, quoted=False, unterminated=False):
        self.text = text
        self.offset = offset
        self.line = line
        self.line_start = line_start
        self.quoted = quoted
        self.unterminated = unterminated

    def at_end(self):
        return self.text == b""

    def is_(self, keyword):
        return not self.quoted and self.text == keyword

    def place(self):
        return (self.offset, self.line, self.line_start)


class _Fault(Exception):
    def __init__(self, place, message):
        super().__init__(message)
        self.place = place
        self.message = message


def _unexpected(token, expected):
    if token.at_end():
        return _Fault(token.place(), "unexpected end of the file; expected %s" % expected)
    is_keyword = token.text in (b"bulge:", b"code:", b"angle:") and not token.quoted
    if not token.quoted and not is_keyword:
        for word in (b"bulge:", b"code:", b"angle:"):
            if token.text.startswith(word):
                return _Fault(token.place(), "expected %s, found %s; a keyword is followed by a "
                              "space" % (expected, show_text(token.text)))
        if token.text.endswith(b":"):
            return _Fault(token.place(), "unknown keyword %s; the keywords are 'bulge:', "
                          "'code:' and 'angle:', in lower case" % show_text(token.text))
    return _Fault(token.place(), "expected %s, found %s" % (expected, show_text(token.text)))


def _bad_number(token, what):
    text = token.text
    body = text[1:] if text.startswith(b"-") else text
    if len(body) >= 2 and body[:1] == b"0" and body[1:2] in b"xX":
        return "expected %s, found %s; numbers are decimal, not hexadecimal" % (
            what, show_text(text))
    if text.startswith(b"+"):
        return "expected %s, found %s; a number has no leading '+'" % (what, show_text(text))
    return "expected %s, found %s" % (what, show_text(text))


class _Reader:
    def __init__(self, data):
        self.text = data
        self.start = len(_BOM) if data.startswith(_BOM) else 0
        self.pos = self.start
        self.line = 1
        self.line_start = self.start
        self.result = ReadResult()
        self.max_code_read = 0
        self.skipped_codes = []
        self.accepted = []  # (name_offset, name_line, code_offset, code_line) per definition

    # --- scanning -------------------------------------------------------------

    def skip_whitespace(self):
        text = self.text
        while self.pos < len(text) and text[self.pos] in _SPACES:
            if text[self.pos] == 10:
                self.line += 1
                self.line_start = self.pos + 1
            self.pos += 1

    def peek(self):
        self.skip_whitespace()
        text, pos = self.text, self.pos
        if pos == len(text):
            return _Token(b"", pos, self.line, self.line_start)
        if text[pos] == 34:  # a double quote
            end = pos + 1
            while end < len(text) and text[end] not in (34, 10):
                end += 1
            if end < len(text) and text[end] == 34:
                return _Token(text[pos:end + 1], pos, self.line, self.line_start, quoted=True)
            return _Token(text[pos:end], pos, self.line, self.line_start, quoted=True,
                          unterminated=True)
        end = pos
        while end < len(text) and text[end] not in _SPACES:
            end += 1
        return _Token(text[pos:end], pos, self.line, self.line_start)

    def consume(self, token):
        self.pos = token.offset + len(token.text)

    def place_at(self, offset, line):
        line_start = offset
        while line_start > self.start and self.text[line_start - 1] != 10:
            line_start -= 1
        return (offset, line, line_start)

    def diagnostic(self, place, severity, message, name, code):
        offset, line, line_start = place
        return Diagnostic(severity, line, offset - line_start + 1, offset, message, name, code)

    # --- reading --------------------------------------------------------------

    def run(self):
        first = self.peek()
        if not first.at_end() and not first.is_(b"bulge:"):
            self.skip(first.place(), _Fault(first.place(), "text before the first 'bulge:' "
                                            "belongs to no bulge definition"), None, None)
        while not self.peek().at_end():
            self.read_definition()
        self.warn_duplicate_names()
        self.reassign_duplicate_codes()
        self.result.diagnostics.sort(key=lambda d: d.offset)  # stable, as the C++ reader's
        return self.result

    def skip(self, start, fault, name, code):
        reason = self.diagnostic(fault.place, "error", fault.message, name, code)
        self.result.diagnostics.append(reason)
        token = self.peek()
        while not token.at_end() and not token.is_(b"bulge:"):
            self.consume(token)
            token = self.peek()
        end = self.pos
        while end > start[0] and self.text[end - 1] in _SPACES:
            end -= 1
        self.result.skipped.append(
            Skipped(reason, self.text[start[0]:end].decode("latin-1")))

    def read_integer(self, what):
        token = self.peek()
        value, status = parse_integer(token.text)
        if status == "ok":
            self.consume(token)
            return value, token.place()
        expected = "an integer %s" % what
        if not looks_numeric(token):
            raise _unexpected(token, expected)
        if status == "range":
            if what == "code":
                raise _Fault(token.place(), "bulge code %s is out of range; a code is an integer "
                             "from 0 to %d" % (_shortened(token.text), MAX_CODE))
            raise _Fault(token.place(), "angle %s is out of range; an angle is an integer from 0 "
                         "to 360" % _shortened(token.text))
        raise _Fault(token.place(), _bad_number(token, expected))

    def read_definition(self):
        start = self.peek()
        self.consume(start)
        state = {"name": None, "code": None}
        try:
            self.read_definition_body(start, state)
        except _Fault as fault:
            if state["code"] is not None:
                self.skipped_codes.append(state["code"])
            self.skip(start.place(), fault, state["name"], state["code"])

    def read_definition_body(self, start, state):
        name_token = self.peek()
        if not name_token.quoted:
            raise _unexpected(name_token, "a bulge name in double quotes after 'bulge:'")
        if name_token.unterminated:
            raise _Fault(name_token.place(), "bulge name has no closing double quote on its line")
        raw = name_token.text[1:-1]
        error = check_name(raw)
        if error:
            offset, line, line_start = name_token.place()
            if len(raw) <= MAX_NAME_LENGTH:
                for i, byte in enumerate(raw):
                    if byte < 32 or byte > 126:
                        offset += 1 + i
                        break
            raise _Fault((offset, line, line_start), error)
        self.consume(name_token)
        state["name"] = name = raw.decode("ascii")
        if self.pos < len(self.text) and self.text[self.pos] not in _SPACES:
            glued = self.peek()
            raise _Fault(glued.place(), "the bulge name's closing double quote must be followed "
                         "by a space, found %s" % show_text(glued.text))

        code_keyword = self.peek()
        if not code_keyword.is_(b"code:"):
            raise _unexpected(code_keyword, "'code:' after the bulge name")
        self.consume(code_keyword)
        wide_code, code_at = self.read_integer("code")
        error = check_code(wide_code)
        if error:
            raise _Fault(code_at, error)
        state["code"] = code = wide_code
        self.max_code_read = max(self.max_code_read, code)

        sections = []
        angles = []
        nxt = self.peek()
        if not nxt.is_(b"angle:"):
            if nxt.is_(b"bulge:"):
                raise _Fault(start.place(), "bulge has no section; it needs at least one "
                             "'angle:' with two keypoints")
            if looks_numeric(nxt):
                raise _Fault(nxt.place(), "keypoint before any 'angle:'; a section starts with "
                             "'angle: N'")
            raise _unexpected(nxt, "'angle:' to start a section")
        while nxt.is_(b"angle:"):
            angle_keyword_at = nxt.place()
            self.consume(nxt)
            angle, angle_at = self.read_integer("angle")
            error = check_angle(angle) or check_section_angle(angle, angles)
            if error:
                raise _Fault(angle_at, error)
            angles.append(angle)
            keypoints, nxt = self.read_keypoints()
            if not nxt.at_end() and not nxt.is_(b"angle:") and not nxt.is_(b"bulge:"):
                raise _unexpected(nxt, "a keypoint (p x y)" if len(keypoints) < 2
                                  else "a keypoint, 'angle:' or 'bulge:'")
            if len(keypoints) < 2:
                raise _Fault(angle_keyword_at, "section at angle %d has %d keypoint%s; a section "
                             "needs at least 2" % (angle, len(keypoints),
                                                   "" if len(keypoints) == 1 else "s"))
            sections.append(Section(angle, keypoints))
        if not nxt.at_end() and not nxt.is_(b"bulge:"):
            raise _unexpected(nxt, "a keypoint, 'angle:' or 'bulge:'")
        self.result.definitions.append(Definition(name, code, sections, start.line))
        self.accepted.append((name_token.offset, name_token.line, code_at[0], code_at[1]))

    def read_keypoints(self):
        keypoints = []
        previous_p = 0.0
        while True:
            values = []
            self.skip_whitespace()
            first_at = (self.pos, self.line, self.line_start)
            for i in range(3):
                token = self.peek()
                value, status = (None, "bad")
                if not token.at_end() and not token.quoted:
                    value, status = parse_double(token.text)
                if status == "ok" and math.isfinite(value):
                    if i == 0 and not (previous_p <= value <= 1.0):
                        raise _Fault(first_at, check_keypoint_p(
                            value, previous_p if keypoints else None))
                    self.consume(token)
                    values.append(value)
                    continue
                keyword = token.is_(b"angle:") or token.is_(b"bulge:")
                if not keyword and looks_numeric(token):
                    raise self.bad_keypoint_number(token)
                if i == 0:
                    return keypoints, token
                numbers = len(keypoints) * 3 + i
                found = "the end of the file" if token.at_end() else show_text(token.text)
                raise _Fault(first_at, "incomplete keypoint: found %d of its 3 numbers (p x y) "
                             "before %s; the section holds %d numbers, not a multiple of 3"
                             % (i, found, numbers))
            previous_p = values[0]
            keypoints.append(Keypoint(*values))

    @staticmethod
    def bad_keypoint_number(token):
        value, status = parse_double(token.text)
        if status == "ok":
            return _Fault(token.place(), "%s is not a finite number; keypoint values are finite "
                          "decimal numbers" % show_text(token.text))
        if status == "range":
            return _Fault(token.place(), "%s is out of the range of a double"
                          % show_text(token.text))
        return _Fault(token.place(), _bad_number(token, "a decimal number"))

    # --- duplicates -----------------------------------------------------------

    def warn_duplicate_names(self):
        first_of = {}
        reported = 0
        summary_at = None
        for i, definition in enumerate(self.result.definitions):
            if definition.name not in first_of:
                first_of[definition.name] = i
                continue
            name_offset, name_line = self.accepted[i][0], self.accepted[i][1]
            reported += 1
            if reported <= WARNINGS_OF_A_KIND:
                first_line = self.accepted[first_of[definition.name]][1]
                self.result.diagnostics.append(self.diagnostic(
                    self.place_at(name_offset, name_line), "warning",
                    'bulge name "%s" is also used by the bulge at line %d'
                    % (_shown_name(definition.name), first_line), definition.name,
                    definition.code))
            elif summary_at is None:
                summary_at = (name_offset, name_line)
        self.summarize(reported, summary_at, "bulge names used more than once")

    def summarize(self, count, at, what):
        if count <= WARNINGS_OF_A_KIND:
            return
        self.result.diagnostics.append(self.diagnostic(
            self.place_at(*at), "warning",
            "%d more warnings of %s from here on are not shown (only the first %d are)"
            % (count - WARNINGS_OF_A_KIND, what, WARNINGS_OF_A_KIND), None, None))

    def reassign_duplicate_codes(self):
        definitions = self.result.definitions
        holder_of = {}
        duplicates = []  # (later, first holder), in file order
        for i, definition in enumerate(definitions):
            if definition.code in holder_of:
                duplicates.append((i, holder_of[definition.code]))
            else:
                holder_of[definition.code] = i
        if not duplicates:
            return
        following = self.max_code_read + 1
        used = None
        candidate = 0
        reported = 0
        summary_at = None
        for i, holder in duplicates:
            definition = definitions[i]
            new_code = None
            if following <= MAX_CODE:
                new_code = following
                following += 1
            else:
                if used is None:
                    used = set(self.skipped_codes) | {d.code for d in definitions}
                while candidate in used:
                    candidate += 1
                if candidate <= MAX_CODE:
                    new_code = candidate
                    candidate += 1
            code_offset, code_line = self.accepted[i][2], self.accepted[i][3]
            reported += 1
            if reported <= WARNINGS_OF_A_KIND:
                holder_text = 'bulge code %d is already used by "%s" (line %d)' % (
                    definition.code, _shown_name(definitions[holder].name),
                    self.accepted[holder][1])
                if new_code is not None:
                    message = '%s; "%s" gets the new code %d' % (
                        holder_text, _shown_name(definition.name), new_code)
                else:
                    message = '%s; no code is left for "%s"' % (holder_text,
                                                               _shown_name(definition.name))
                self.result.diagnostics.append(self.diagnostic(
                    self.place_at(code_offset, code_line), "warning", message, definition.name,
                    definition.code))
            elif summary_at is None:
                summary_at = (code_offset, code_line)
            if new_code is not None:
                definition.code = new_code
        self.summarize(reported, summary_at, "bulge codes used more than once")


def read_catalogue(data):
    """The catalogue in `data` (bytes, or str taken as UTF-8), read as docs/format.md says."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    return _Reader(bytes(data)).run()


def read_catalogue_file(path):
    with open(path, "rb") as f:
        return read_catalogue(f.read())


def find_project(start):
    """The nearest folder at or above `start` that holds `misc_data/` (docs/projects.md,
    "Finding the project", rule 2), or None."""
    folder = os.path.abspath(start)
    while True:
        if os.path.isdir(os.path.join(folder, "misc_data")):
            return folder
        parent = os.path.dirname(folder)
        if parent == folder:
            return None
        folder = parent


def catalogue_path(project):
    return os.path.join(project, "misc_data", "bulge_types")
