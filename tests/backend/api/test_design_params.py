"""The design parameters over the API: the upload form has every field of DesignParams under
its own name, and ``PUT /api/designs/{id}/options`` re-checks the stored file with others;
on the real wall of ``shared/designs``."""

from __future__ import annotations

import json
from collections.abc import Iterator

import httpx
import pytest
from backend_helpers import LiveServer, make_settings, upload
from helpers import SHARED_DESIGNS

from planner.formats.params import DesignParams

WALL_GLB = SHARED_DESIGNS / "wall_52" / "design.glb"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    settings = make_settings(tmp_path_factory.mktemp("params"), auth="token", executor="none")
    with LiveServer(settings) as srv:
        yield srv


def _assumed(design: dict[str, object]) -> set[str]:
    summary = design["summary"]
    assert isinstance(summary, dict)
    return {a["parameter"] for a in summary["assumed"]}


def test_the_upload_form_is_the_parameter_set(client: httpx.Client) -> None:
    """The OpenAPI form of the upload and the options body carry every parameter, same name."""
    doc = client.get("/api/openapi.json").json()
    body = doc["paths"]["/api/designs"]["post"]["requestBody"]["content"]["multipart/form-data"]
    ref = body["schema"]["$ref"].rsplit("/", 1)[1]
    form = doc["components"]["schemas"][ref]["properties"]
    assert set(DesignParams.model_fields) | {"file", "name"} == set(form)
    for name, info in DesignParams.model_fields.items():
        assert form[name].get("description") == info.description or name == "supports"
    put = doc["paths"]["/api/designs/{design_id}/options"]["put"]
    assert "requestBody" in put


def test_upload_with_parameters_and_recheck(client: httpx.Client) -> None:
    data = WALL_GLB.read_bytes()
    plain = upload(client, data, "wall.glb")
    assert plain.status_code == 201, plain.text
    timber = plain.json()
    assert {"material", "friction", "up_axis", "ground_z"} <= _assumed(timber)
    r = upload(client, data, "wall.glb", material="stone", friction="0.7", ground_z="-0.1")
    assert r.status_code == 201, r.text
    stone = r.json()
    assert stone["summary"]["friction"] == 0.7
    assert stone["options"]["material"] == "stone" and stone["options"]["friction"] == 0.7
    assert not {"material", "friction", "ground_z"} & _assumed(stone)
    ratio = stone["summary"]["total_mass_kg"] / timber["summary"]["total_mass_kg"]
    assert ratio == pytest.approx(2500 / 450, rel=1e-6)

    # Re-check the first upload with the stone's parameters: no new file, the same figures.
    path = f"/api/designs/{timber['id']}/options"
    again = client.put(path, json={"material": "stone", "friction": 0.7, "ground_z": -0.1})
    assert again.status_code == 200, again.text
    got = again.json()
    assert got["id"] == timber["id"]
    assert got["summary"]["total_mass_kg"] == stone["summary"]["total_mass_kg"]
    assert client.get(f"/api/designs/{timber['id']}").json()["options"]["friction"] == 0.7

    # A parameter the loader refuses: a problem naming the field, the design unchanged.
    bad = client.put(path, json={"material": "unobtainium"})
    assert bad.status_code == 422, bad.text
    assert bad.json()["field"] == "material" and "density" in bad.json()["detail"]
    assert client.get(f"/api/designs/{timber['id']}").json()["options"]["material"] == "stone"
    unknown = client.put(path, json={"friction": 0.7, "mu": 0.7})
    assert unknown.status_code == 422 and "mu" in unknown.json()["detail"]

    # Once a job is planned with its parameters, the design keeps them.
    assert client.post("/api/jobs", json={"design_id": timber["id"]}).status_code == 201
    locked = client.put(path, json={"friction": 0.5})
    assert locked.status_code == 409 and locked.json()["code"] == "design-in-use"


@pytest.mark.parametrize(
    ("form", "where"),
    [({"friction": "5"}, "friction"), ({"density": "-1"}, "density"), ({"mu": "0.5"}, "mu")],
)
def test_bad_form_parameters_are_problems(
    client: httpx.Client, form: dict[str, str], where: str
) -> None:
    r = upload(client, WALL_GLB.read_bytes(), "wall.glb", **form)
    assert r.status_code == 422, r.text
    assert where in r.json()["detail"]


def _compas_wall() -> bytes:
    """The shared wall as a compas_assembly Assembly's JSON (no interfaces: found on load)."""
    pytest.importorskip("compas_assembly")
    from design_files import compas_assembly_json

    import planner

    return compas_assembly_json(planner.load_design(SHARED_DESIGNS / "wall_52"), False)


def test_a_compas_assembly_uploads_and_a_dirty_one_names_the_block(client: httpx.Client) -> None:
    data = _compas_wall()
    r = upload(client, data, "wall.json", friction="0.7")
    assert r.status_code == 201, r.text
    d = r.json()
    assert d["format"] == "compas" and d["elements"] == 52 and d["summary"]["contacts"] == 80
    assert d["summary"]["friction"] == 0.7
    doc = json.loads(data)
    doc["data"]["graph"]["data"]["node"]["3"]["block"] = None
    bad = upload(client, json.dumps(doc).encode(), "wall.json")
    assert bad.status_code == 422, bad.text
    assert bad.json()["element"] == "3" and "no block" in bad.json()["detail"]


def test_an_ifc_file_uploads_and_says_what_it_merged(client: httpx.Client) -> None:
    pytest.importorskip("ifcopenshell")
    from design_files import ifc_site

    data = ifc_site().m.to_string().encode()
    r = upload(client, data, "site.ifc", ground_z="0")
    assert r.status_code == 201, r.text
    d = r.json()
    assert d["format"] == "ifc" and d["elements"] == 5
    assert any("merged IfcElementAssembly" in w for w in d["summary"]["warnings"])
    bad = upload(client, b"ISO-10303-21;\nnot really", "site.ifc")
    assert bad.status_code == 422 and "IFC file cannot be read" in bad.json()["detail"]


def test_the_client_sends_the_parameters_by_name(server: LiveServer) -> None:
    """``montage submit``'s client: DesignParams in, the same parameters on the stored design,
    and a re-check through the client."""
    from backend.client import ApiError, MontageClient

    token = server.state.accounts.create_token("client-params")
    client = MontageClient(server.url, token=token)
    try:
        params = DesignParams(
            material="stone", friction=0.65, supports=["0"], plane_tolerance=0.004
        )
        d = client.upload(WALL_GLB, params=params, up_axis="z")
        assert d["options"]["material"] == "stone" and d["options"]["friction"] == 0.65
        assert d["options"]["supports"] == ["0"] and d["options"]["up_axis"] == "z"
        assert d["summary"]["tolerances"]["plane_tolerance_mm"] == 4.0
        again = client.set_options(d["id"], DesignParams(friction=0.5))
        assert again["summary"]["friction"] == 0.5 and again["options"]["material"] is None
        with pytest.raises(ApiError) as err:
            client.set_options(d["id"], DesignParams(supports=["no-such-block"]))
        assert err.value.status == 422 and err.value.problem["element"] == "no-such-block"
    finally:
        client.close()
