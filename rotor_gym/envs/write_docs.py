"""Rewrites the generated argument tables of docs/environments.md from the core's schema:
``python -m rotor_gym.envs.write_docs docs/environments.md`` (tests/test_schema.py checks the
file is up to date)."""

from __future__ import annotations

import sys

from rotor_gym.envs._docs import arguments_table

BEGIN, END = "<!-- arguments: generated from the core's schema -->", "<!-- end of generated arguments -->"


def section() -> str:
    parts = [BEGIN, ""]
    for env_id, task in (("RotorDrop-v0", "drop"), ("RotorLevitate-v0", "levitate")):
        parts += [f"`{env_id}`:", "", arguments_table(task, indent="", code="`").rstrip(), ""]
    return "\n".join(parts + [END])


def rewritten(text: str) -> str:
    start, stop = text.index(BEGIN), text.index(END) + len(END)
    return text[:start] + section() + text[stop:]


def main(paths: list[str]) -> None:
    for p in paths:
        with open(p, encoding="utf-8") as f:
            text = f.read()
        new = rewritten(text)
        if new != text:
            with open(p, "w", encoding="utf-8") as f:
                f.write(new)
        print(p, "rewritten" if new != text else "up to date")


if __name__ == "__main__":
    main(sys.argv[1:])
