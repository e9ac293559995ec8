"""The spec's YAML form as a JSON schema, and the page's TypeScript types written from it.

The page edits a spec in its YAML form (what ``anima.spec.to_dict`` returns and
``POST /api/check`` takes). That form is the models' own JSON schema
(``Spec.model_json_schema()``) except where the model normalizes what the file says
(:data:`YAML_FORM`), so the TypeScript types, the defaults and the choices of the
page's inputs come from ``anima.spec`` alone. ``python -m anima.studio.spec_schema``
rewrites :data:`TYPESCRIPT_FILE`; a test fails when that file is stale.
"""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import TypeAdapter

from anima import spec as spec_lib

TYPESCRIPT_FILE = Path(__file__).parent / "web" / "src" / "spec.generated.ts"

DEGREES = {"type": "object", "additionalProperties": {"type": "number"}}  # {DoF: degrees}
SCENE_FORM = {
    "type": "object",
    "description": "The scene in the file: its type and the options that differ from their defaults.",
    "properties": {"type": {"type": "string"}},
    "additionalProperties": {"type": "number"},
}
# The fields whose YAML form is not the model's: the scene is flat, poses and the
# initial pose are a name (a file, a pose) or the angles themselves.
YAML_FORM = {
    "scene": {"anyOf": [{"type": "string"}, {"$ref": "#/$defs/SceneForm"}]},
    "poses": {"anyOf": [{"type": "string"}, {"type": "object", "additionalProperties": DEGREES}]},
    "initial_pose": {"anyOf": [{"type": "string"}, DEGREES]},
    "mirror": {"anyOf": [{"type": "boolean"}, {"$ref": "#/$defs/Mirror"}, {"type": "null"}]},
}
MODEL_ONLY = ("base_dir", "poses_file", "initial_pose_name")  # filled in by the model
PRIMITIVES = {"string": "string", "number": "number", "integer": "number", "boolean": "boolean",
              "null": "null"}


def yaml_form_schema() -> dict:
    """The JSON schema of a spec's YAML form; ``$defs`` holds its sections' models and
    ``RewardTerm`` (a row of the check report's ``rewards``, less ``source``)."""
    schema = spec_lib.Spec.model_json_schema()
    for field in MODEL_ONLY:
        del schema["properties"][field]
    schema["properties"].update(YAML_FORM)
    schema["title"] = "SpecForm"
    schema["description"] = "A spec in its YAML form: the user's structure, defaults mostly left out."
    defs = schema.pop("$defs")
    del defs["Scene"]
    defs["SceneForm"] = SCENE_FORM
    defs["RewardTerm"] = TypeAdapter(spec_lib.RewardTerm).json_schema()
    return {**schema, "$defs": dict(sorted(defs.items()))}


def ts_type(schema: dict) -> str:
    """The TypeScript type of a JSON schema (the subset pydantic writes)."""
    if "$ref" in schema:
        return schema["$ref"].rsplit("/", 1)[1]
    if "anyOf" in schema:
        return " | ".join(dict.fromkeys(ts_type(s) for s in schema["anyOf"]))
    if "enum" in schema:
        return " | ".join(json.dumps(v) for v in schema["enum"])
    kind = schema.get("type")
    if kind == "array":
        if "prefixItems" in schema:
            return f"[{', '.join(ts_type(s) for s in schema['prefixItems'])}]"
        item = ts_type(schema["items"])
        return f"({item})[]" if " " in item else f"{item}[]"
    if kind == "object":
        return "{ " + " ".join(_members(schema)) + " }"
    return PRIMITIVES[kind]


def _members(schema: dict) -> list[str]:
    """An object's members: its properties (``?`` unless required), then an index
    signature for other keys when it takes them."""
    required = set(schema.get("required", ()))
    props = schema.get("properties", {})
    out = [f"{name}{'' if name in required else '?'}: {ts_type(s)};" for name, s in props.items()]
    extra = schema.get("additionalProperties")
    if isinstance(extra, dict):  # TypeScript: the index type covers the properties' types
        values = [ts_type(extra), *(ts_type(s) for s in props.values())]
        if set(props) - required:
            values.append("undefined")
        out.append(f"[key: string]: {' | '.join(dict.fromkeys(values))};")
    return out


def _doc(schema: dict, indent: str = "") -> list[str]:
    """The schema's description, first paragraph, as a JSDoc comment."""
    text = schema.get("description", "").split("\n\n")[0].replace("\n", " ").strip()
    return [f"{indent}/** {text} */"] if text else []


def _interface(name: str, schema: dict) -> list[str]:
    return [*_doc(schema), f"export interface {name} {{",
            *(f"  {m}" for m in _members(schema)), "}"]


def _choices(schema: dict) -> list[str]:
    """The values a property's enum allows (also inside an anyOf with null)."""
    for option in [schema, *schema.get("anyOf", [])]:
        if "enum" in option:
            return option["enum"]
    return []


def _table(name: str, doc: str, defs: dict, pick) -> list[str]:
    """``export const NAME = {Model: {field: value}}``: ``pick`` gives a field's value
    (or None to leave it out)."""
    lines = [f"/** {doc} */", f"export const {name} = {{"]
    for model, schema in defs.items():
        entries = {k: v for k, s in schema.get("properties", {}).items() if (v := pick(s)) is not None}
        if entries:
            body = ", ".join(f"{k}: {json.dumps(v)}" for k, v in entries.items())
            lines.append(f"  {model}: {{ {body} }},")
    return [*lines, "} as const;"]


def typescript(schema: dict) -> str:
    """The TypeScript module of :data:`TYPESCRIPT_FILE`: an interface per model, the
    fields' defaults and the choices of each enum field."""
    defs = schema["$defs"]
    lines = ["// Generated by `python -m anima.studio.spec_schema` from anima.spec's models: do not",
             "// edit (tests/test_studio.py fails when it is stale). The spec's YAML form, as",
             "// anima.spec.to_dict returns it and POST /api/check takes it.", ""]
    lines += _interface("SpecForm", schema)
    for name, model in defs.items():
        lines += ["", *_interface(name, model)]
    lines += ["", *_table("DEFAULTS", "Each field's default, where the model has one.", defs,
                          lambda s: s.get("default"))]
    lines += ["", *_table("CHOICES", "The values of each field that takes one of a few.", defs,
                          lambda s: _choices(s) or None)]
    return "\n".join(lines) + "\n"


def write(path: Path = TYPESCRIPT_FILE) -> Path:
    path.write_text(typescript(yaml_form_schema()), encoding="utf-8")
    return path


if __name__ == "__main__":
    print(f"wrote {write()}")
