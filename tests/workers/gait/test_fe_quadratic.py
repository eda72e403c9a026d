"""Quadratic tetrahedra (C3D10) of the stance deck (``workers.gait.fe_quadratic``, issue 6 locking).

Connectivity checks on a structured block and on the coarse template's stance mesh (no ccx
analysis): positive volumes, midside nodes at edge midpoints in ccx's node order, one midside
node per edge, rigid-body membership of the midside nodes, and the deck's cards.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from workers.errors import TemplateError
from workers.gait.ccx_runner import run_ccx
from workers.gait.contact_deck import block_tets
from workers.gait.fe_deck import BONES_SET, FrameLoad, write_stance_deck
from workers.gait.fe_quadratic import (C3D10_EDGES, c3d10_connectivity, midside_coordinates,
                                       midside_labels, quadratic_tets, tet10_volumes)
from workers.gait.stance_mesh import stance_mesh


def _linear_volumes(nodes, tets):
    p = nodes[tets]
    return np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]),
                     p[:, 3] - p[:, 0]) / 6.0


def test_c3d10_connectivity_of_a_block():
    nodes, tets = block_tets((10.0, 8.0, 6.0), (3, 2, 2), (0.0, 0.0, 0.0))
    conn, edges = c3d10_connectivity(tets, len(nodes))
    coords = np.vstack([nodes, midside_coordinates(nodes, edges)])
    assert conn.shape == (len(tets), 10)
    np.testing.assert_array_equal(conn[:, :4], tets)
    # Midside node 5..10 at the midpoint of corners (1,2) (2,3) (3,1) (1,4) (2,4) (3,4).
    for k, (a, b) in enumerate(C3D10_EDGES):
        np.testing.assert_allclose(coords[conn[:, 4 + k]],
                                   0.5 * (coords[conn[:, a]] + coords[conn[:, b]]), atol=1e-12)
    # One midside node per edge: the edges are unique, every edge is used, and two elements
    # sharing an edge share its midside node.
    assert len(np.unique(edges, axis=0)) == len(edges)
    assert set(np.unique(conn[:, 4:])) == set(range(len(nodes), len(nodes) + len(edges)))
    seen = {}
    for row in conn:
        for k, (a, b) in enumerate(C3D10_EDGES):
            key = tuple(sorted((row[a], row[b])))
            assert seen.setdefault(key, row[4 + k]) == row[4 + k]
    assert len(seen) == len(edges)
    # Euler on a structured block: the number of distinct edges of the Kuhn split.
    nx, ny, nz = 3, 2, 2
    n_vertices = (nx + 1) * (ny + 1) * (nz + 1)
    # V - E + F - T = 1 for a ball.
    faces = np.unique(np.sort(tets[:, [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]]
                              .reshape(-1, 3), axis=1), axis=0)
    assert n_vertices - len(edges) + len(faces) - len(tets) == 1
    # Straight-sided: the quadratic volumes equal the linear ones, all positive.
    v10 = tet10_volumes(coords, conn)
    np.testing.assert_allclose(v10, _linear_volumes(nodes, tets), rtol=1e-10)
    assert (v10 > 0).all() and v10.sum() == pytest.approx(10.0 * 8.0 * 6.0)


def test_midside_labels_follow_both_ends():
    edges = np.array([[0, 1], [1, 2], [2, 3], [0, 3]])
    labels = np.array([1, 1, 2, 0])
    np.testing.assert_array_equal(midside_labels(labels, edges), [1, 0, 0, 0])
    edges, tet_edges = quadratic_tets(np.array([[0, 1, 2, 3]]))
    assert len(edges) == 6 and sorted(tet_edges[0]) == list(range(6))


def test_stance_mesh_c3d10_rigid_midside_nodes_and_deck(coarse_template, tmp_path):
    model = coarse_template
    with pytest.raises(TemplateError):
        stance_mesh(model, element="C3D20")
    linear = stance_mesh(model, mtp_hinge=True)
    mesh = stance_mesh(model, mtp_hinge=True, element="C3D10")
    np.testing.assert_array_equal(mesh.tets, linear.tets)
    np.testing.assert_array_equal(mesh.slave_faces, linear.slave_faces)
    tets = np.asarray(model.tets)[mesh.tets]
    assert mesh.tet_edges.shape == (mesh.n_tets, 6) and len(mesh.edges) == len(
        np.unique(np.sort(tets[:, C3D10_EDGES].reshape(-1, 2), axis=1), axis=0))
    # A midside node is on a rigid body exactly when both ends of its edge are on it.
    foot = np.isin(mesh.edges, mesh.rigid_nodes).all(axis=1)
    toes = np.isin(mesh.edges, mesh.toe_nodes).all(axis=1)
    np.testing.assert_array_equal(mesh.edge_body == 1, foot)
    np.testing.assert_array_equal(mesh.edge_body == 2, toes)
    assert foot.any() and toes.any() and (mesh.edge_body == 0).any()
    # Slave faces keep no rigid node, corner or midside.
    skin = np.asarray(model.skin_faces)[mesh.slave_faces]
    face_edges = np.sort(skin[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    index = {tuple(e): k for k, e in enumerate(mesh.edges.tolist())}
    assert all(mesh.edge_body[index[tuple(e)]] == 0 for e in face_edges.tolist())

    deck = write_stance_deck(mesh, FrameLoad(0.0, 764.0), tmp_path / "c3d10.inp", dry_run=True)
    lines = deck.path.read_text().splitlines()
    assert deck.info["element"] == "C3D10" and deck.info["midside_nodes"] == len(mesh.edges)
    headers = [k for k, line in enumerate(lines) if line.startswith("*ELEMENT, TYPE=C3D10")]
    assert headers and not any(line.startswith("*ELEMENT, TYPE=C3D4") for line in lines)
    first = [int(v) for v in lines[headers[0] + 1].split(",")]
    assert len(first) == 11
    tet = np.asarray(model.tets)[first[0] - 1]
    np.testing.assert_array_equal(first[1:5], tet + 1)
    # Midside ids follow the model nodes; their coordinates are the posed edge midpoints.
    node_rows = {}
    start = lines.index("*NODE") + 1
    for line in lines[start:]:
        if line.startswith("*"):
            break
        values = line.split(",")
        node_rows[int(values[0])] = np.array([float(v) for v in values[1:]])
    for k, (a, b) in enumerate(C3D10_EDGES):
        np.testing.assert_allclose(node_rows[first[5 + k]],
                                   0.5 * (node_rows[tet[a] + 1] + node_rows[tet[b] + 1]),
                                   atol=1e-6)
    start = lines.index(f"*NSET, NSET={BONES_SET}") + 1
    rigid = []
    for line in lines[start:]:
        if line.startswith("*"):
            break
        rigid += [int(v) for v in line.split(",")]
    np.testing.assert_array_equal(np.sort(rigid), np.sort(mesh.rigid_ids(1)))
    assert np.isin(mesh.midside_ids[foot], rigid).all()
    assert max(len(line) for line in lines) <= 132
    if shutil.which("ccx"):
        # ccx reads the quadratic model through the contact set-up (~5 s).
        result = run_ccx(deck.path, timeout_s=60, check=False)
        log = result.log.read_text()
        assert "*ERROR" not in log and "Determining the structure of the matrix" in log


def test_c3d10_touch_step_controls(coarse_template, tmp_path):
    """C3D10 only: ccx's user average force in the touch step, reset in the load step, and the
    toes' hinge rotation held in the touch step (``docs/fe_model.md``)."""
    load = FrameLoad(0.0, 764.0)
    linear = write_stance_deck(stance_mesh(coarse_template, mtp_hinge=True), load,
                               tmp_path / "c3d4.inp").path.read_text()
    assert "*CONTROLS" not in linear
    body = write_stance_deck(stance_mesh(coarse_template, mtp_hinge=True, element="C3D10"), load,
                             tmp_path / "c3d10.inp").path.read_text()
    touch, loaded = body.split("** ---- step 2", 1)
    assert touch.count("*CONTROLS, PARAMETERS=FIELD\n0.005, 0.01, 0.01, 0.01, ") == 1
    assert loaded.count("*CONTROLS, RESET") == 1 and "PARAMETERS=FIELD" not in loaded
    toes_rot = int(body.split("*NSET, NSET=toes_rot\n", 1)[1].split("\n", 1)[0])
    assert f"\n{toes_rot}, 2, 2, 0.\n" in touch and f"\n{toes_rot}, 2, 2" not in loaded
