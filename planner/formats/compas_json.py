"""COMPAS assemblies: the JSON of ``compas_assembly`` (an ``Assembly``: a graph of ``Block``
meshes, ``is_support`` flags and, where computed, interfaces) and of ``compas_model`` (a
``Model``: elements with their geometry, a graph of contacts).

The meshes, shapes and transformations are decoded by the ``compas`` package itself
(``compas.data.json_loads``: a ``Block`` falls back to its ``compas.datastructures/Mesh``
parent, so ``compas_assembly`` need not be installed). The graph around them is plain JSON,
read here. Blocks are in world coordinates (COMPAS is Z-up and unitless; metres are taken),
and each node key is the element id. The graph's edges are the file's own contact list,
compared with what the geometry finds (``contacts="file"`` chooses it).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from planner.errors import MeshError, SchemaError
from planner.formats.raw import ListedContact, RawDesign, RawElement
from planner.formats.schema import StructureSpec

#: The dtypes this reader takes, by their package.
ASSEMBLY = "compas_assembly.datastructures/Assembly"
MODEL = "compas_model.models/Model"


def is_compas(doc: Any) -> bool:
    """Whether a parsed JSON document is a COMPAS assembly or model."""
    dtype = doc.get("dtype") if isinstance(doc, dict) else None
    return isinstance(dtype, str) and dtype.split("/")[0].split(".")[0] in (
        "compas_assembly",
        "compas_model",
    )


def _decode(obj: Any, where: str, element: str | None) -> Any:
    """A COMPAS object from its JSON data, decoded by compas (parent classes as fallback)."""
    from compas.data import json_loads

    try:
        return json_loads(json.dumps(obj))
    except Exception as exc:  # compas raises DecoderError, ValueError, KeyError, TypeError
        raise SchemaError(
            f"compas cannot decode this object ({type(exc).__name__}: {exc})",
            element=element,
            field=where,
            code="compas-undecodable",
        ) from exc


def _arrays(geometry: Any, where: str, element: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a decoded compas Mesh or Shape."""
    if hasattr(geometry, "to_vertices_and_faces"):
        try:
            V, faces = geometry.to_vertices_and_faces(triangulated=True)
        except TypeError:  # a Shape: to_vertices_and_faces(triangulated=...) differs
            V, faces = geometry.to_vertices_and_faces()
        except Exception as exc:
            raise MeshError(
                f"the block's mesh cannot be triangulated ({exc})",
                element=element,
                field=where,
                code="mesh-invalid",
            ) from exc
        tris = [f[:1] + f[k : k + 2] for f in faces for k in range(1, len(f) - 1)]
        if len(V) and tris:
            return np.asarray(V, dtype=float), np.asarray(tris, dtype=np.int64)
    raise MeshError(
        f"the element has no mesh we read ({type(geometry).__name__}); a block needs a "
        "compas Mesh or Shape",
        element=element,
        field=where,
        code="mesh-empty",
    )


def _graph(doc: Any, where: str) -> tuple[dict[str, Any], dict[str, Any], dict]:
    """(nodes, node defaults, edges) of a compas Graph's JSON."""
    graph: dict[str, Any] = {}
    if isinstance(doc, dict):
        graph = doc["data"] if isinstance(doc.get("data"), dict) else doc
    nodes = graph.get("node")
    if not isinstance(nodes, dict) or not nodes:
        raise SchemaError(
            "the graph has no nodes: the file holds no blocks",
            field=f"{where}.node",
            code="compas-empty",
        )
    defaults = graph.get("default_node_attributes") or {}
    edges = graph.get("edge") or {}
    return nodes, defaults if isinstance(defaults, dict) else {}, edges


def _edges(edges: Any, where: str) -> list[ListedContact]:
    out = []
    if isinstance(edges, dict):
        for u, nbrs in edges.items():
            for v in nbrs if isinstance(nbrs, dict) else ():
                out.append(ListedContact(str(u), str(v), f"{where}.edge.{u}.{v}"))
    return out


def from_compas(data: bytes, content_hash: str) -> RawDesign:
    """A COMPAS assembly or model JSON."""
    try:
        doc = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SchemaError(
            f"the COMPAS file is not valid JSON ({exc})", field="file", code="json-invalid"
        ) from exc
    dtype = str(doc.get("dtype"))
    if not isinstance(doc, dict):
        raise SchemaError("the COMPAS file is not a JSON object", field="file", code="json-invalid")
    body: dict[str, Any] = doc["data"] if isinstance(doc.get("data"), dict) else {}
    if dtype.startswith("compas_model"):
        elements, listed = _model_elements(body)
        kind = "compas_model Model"
    else:
        elements, listed = _assembly_elements(body)
        kind = "compas_assembly Assembly"
    attributes: dict[str, Any] = (
        body["attributes"] if isinstance(body.get("attributes"), dict) else {}
    )
    name = attributes.get("name") or body.get("name") or "design"
    return RawDesign(
        name=str(name)[:200],
        elements=elements,
        source_format="compas",
        units="m",
        up_axis="z",
        material="stone",
        structure=StructureSpec(joint_model="dry"),
        metadata={"dtype": dtype},
        content_hash=content_hash,
        contact_list=listed,
        stated=frozenset({"up_axis"}),  # COMPAS's world is Z-up
        material_reason=f"a {kind} names no material; its blocks are taken as masonry",
    )


def _assembly_elements(body: dict[str, Any]) -> tuple[list[RawElement], list[ListedContact]]:
    nodes, defaults, edges = _graph(body.get("graph"), "graph")
    elements = []
    for key, attrs in nodes.items():
        where = f"graph.node.{key}"
        attrs = {**defaults, **(attrs if isinstance(attrs, dict) else {})}
        block = attrs.get("block")
        if block is None:
            raise MeshError(
                "the node has no block", element=str(key), field=where, code="mesh-empty"
            )
        V, F = _arrays(_decode(block, f"{where}.block", str(key)), f"{where}.block", str(key))
        elements.append(
            RawElement(
                id=str(key),
                name=str(attrs.get("name") or key),
                vertices=V,
                faces=F,
                T_file_element=None,
                field=where,
                support=bool(attrs.get("is_support")),
            )
        )
    return elements, _edges(edges, "graph")


def _model_elements(body: dict[str, Any]) -> tuple[list[RawElement], list[ListedContact]]:
    """compas_model: each graph node names an element by guid; its geometry is a Mesh or a
    Shape in its data (``geometry``, ``mesh``, ``shape``), moved by its ``transformation``."""
    table: dict[str, Any] = body["elements"] if isinstance(body.get("elements"), dict) else {}
    nodes, _, edges = _graph(body.get("graph"), "graph")
    elements = []
    for key, attrs in nodes.items():
        where = f"graph.node.{key}"
        guid = attrs.get("element") if isinstance(attrs, dict) else None
        item = table.get(guid) if isinstance(guid, str) else None
        data = item.get("data") if isinstance(item, dict) else None
        if not isinstance(data, dict):
            raise SchemaError(
                f"the node names element {guid!r}, which the model does not hold",
                element=str(key),
                field=where,
                code="compas-element-missing",
            )
        geometry = next((data[k] for k in ("geometry", "mesh", "shape") if data.get(k)), None)
        if geometry is None:
            raise MeshError(
                "the element stores no geometry (compas_model's base Element does not save "
                "it): export the blocks as a compas_assembly Assembly, or elements that "
                "keep their mesh",
                element=str(key),
                field=f"elements.{guid}",
                code="mesh-empty",
            )
        V, F = _arrays(_decode(geometry, f"elements.{guid}", str(key)), where, str(key))
        if data.get("transformation"):
            T = np.asarray(_decode(data["transformation"], where, str(key)).matrix, dtype=float)
            V = V @ T[:3, :3].T + T[:3, 3]
        elements.append(
            RawElement(
                id=str(key),
                name=str(data.get("name") or key),
                vertices=V,
                faces=F,
                T_file_element=None,
                field=where,
                support=bool(data.get("is_support")),
            )
        )
    return elements, _edges(edges, "graph")
