"""Errors that algcl reports to users: one line each, naming where the problem is."""

from __future__ import annotations


class AlgclError(Exception):
    """A user's mistake or an environment problem; the CLI prints it without a traceback."""


class EqError(AlgclError):
    """A problem at a place in an equation file.

    The message reads ``file:line:col: what`` followed by the source line and a caret.
    """

    def __init__(self, message: str, line: int, col: int, source: str = "", filename: str = "<text>"):
        self.message, self.line, self.col = message, line, col
        self.filename, self.source = filename, source
        super().__init__(self._formatted())

    def _formatted(self) -> str:
        text = f"{self.filename}:{self.line}:{self.col}: {self.message}"
        # Lines end at "\n" only, as the tokenizer counts them (str.splitlines would also split at
        # "\r", form feeds and more, and show another line than the one meant).
        lines = self.source.split("\n")
        if 1 <= self.line <= len(lines):
            line = _shown(lines[self.line - 1].removesuffix("\r"))
            # The column counts characters, a tab as one: the caret line repeats the tabs before the
            # caret, so the caret sits under the place whatever the tab width.
            pad = "".join("\t" if c == "\t" else " " for c in line[:self.col - 1])
            text += f"\n    {line}\n    {pad}^"
        return text


def _shown(line: str) -> str:
    """*line* with a carriage return (white space to the tokenizer) as a space and other control
    characters but tabs as '?', one character for one, so they neither move the caret nor act on
    the terminal."""
    return "".join(" " if c == "\r" else "?" if (ord(c) < 32 and c != "\t") or ord(c) == 127 else c
                   for c in line)
