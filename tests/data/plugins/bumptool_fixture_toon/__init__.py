"""A third-party technique: toon (cel) shading in a few bands, using the shared shader library."""

from pathlib import Path

from bumptool import Param, Technique, hookimpl


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="toon",
            label="Toon (fixture)",
            description="Diffuse lighting quantised into bands.",
            shader_dir=Path(__file__).parent / "shaders",
            fragment="toon.frag",
            params=(
                Param("bands", "int", 3, min=1, max=8, step=1, label="Bands"),
                Param("tint", "colour", (1.0, 0.9, 0.8), label="Tint"),
                Param("outline", "bool", True, label="Dark rim"),
                Param("mode", "choice", "soft", choices=("soft", "hard"), label="Band edges"),
            ),
            needs=frozenset({"uvs", "diffuse"}),
            min_gl=410,
        )
    )
