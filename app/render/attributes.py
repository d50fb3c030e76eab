"""The one way a vertex buffer is bound to a program's attributes.

A driver drops every input the linked program does not read (flat mode with one-sided
directional lights and no specular never reads a face's centroid), and moderngl then
raises KeyError for a name bound to it. So a binding is built from the attributes the
program really has: a field it lacks is skipped with padding of its size, and a buffer
the program reads nothing from is left out. Which layout a program draws is decided by
its key (app/render/variants.py `ProgramKey.layout`), never by which names survived.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import moderngl


@dataclass(frozen=True)
class Field:
    """One attribute of an interleaved vertex: its name, moderngl format and size."""

    name: str
    format: str
    nbytes: int


def floats(*names: str) -> tuple[Field, ...]:
    """Fields of three float32 each (`3f`, 12 bytes), in order."""
    return tuple(Field(name, "3f", 12) for name in names)


def binding(program: moderngl.Program, buffer: moderngl.Buffer, fields: Sequence[Field]
            ) -> list[tuple]:
    """vertex_array content for `buffer` holding `fields` per vertex: the attributes
    `program` has, the rest skipped; [] when it has none of them."""
    names = [f.name for f in fields if f.name in program]
    if not names:
        return []
    fmt = " ".join(f.format if f.name in program else f"{f.nbytes}x" for f in fields)
    return [(buffer, fmt, *names)]


def vertex_array(ctx: moderngl.Context, program: moderngl.Program, buffer: moderngl.Buffer,
                 fields: Sequence[Field], index_buffer: moderngl.Buffer | None = None
                 ) -> moderngl.VertexArray:
    """A vertex array over `buffer` (u4 indices from `index_buffer`, if any) for `program`."""
    return ctx.vertex_array(program, binding(program, buffer, fields), index_buffer=index_buffer,
                            index_element_size=4)
