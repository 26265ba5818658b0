"""How a MetaWorld scene looks to FLAP: fast small renders, the camera's orientation, appearance and viewpoint
variants."""

from __future__ import annotations

import mujoco
import numpy as np

CAMERAS = ("topview", "corner", "corner2", "corner3", "behindGripper", "gripperPOV")
UPSIDE_DOWN = {"corner", "corner2", "corner3"}  # these MetaWorld cameras render rotated by 180 degrees


SCENE_CAMERAS = {"topview", "corner", "corner2", "corner3"}  # a metre of table across the view
MESH_CELL_PIXELS = 0.5  # mesh detail kept: one vertex per half a pixel's width of table
# A viewpoint variant moves the camera by up to this much along each world axis and turns it by up to this
# many degrees about a random axis: the view changes as much as a re-mounted real camera's, and stays far
# from every other named camera (corner2 and corner3, the nearest two, are 0.6 m and 30 degrees apart).
VIEWPOINT_SHIFT = 0.1
VIEWPOINT_TILT_DEGREES = 10.0


def configure_fast_rendering(model, camera: str, image_size: int, full_meshes: bool = False) -> None:
    """No shadows, multisampling or reflections (2x the render rate of software GL at small sizes), and,
    for the cameras that see the whole table, meshes drawn with no more detail than ``image_size`` pixels
    can show (2.6x again at 48 px: the Sawyer's 68,000 triangles are most of a draw). Call it before the
    first render: the GL context takes the model's meshes and shadow settings when it is made."""
    model.vis.quality.shadowsize = 0
    model.vis.quality.offsamples = 0
    model.light_castshadow[:] = 0
    model.mat_reflectance[:] = 0
    if camera in SCENE_CAMERAS and not full_meshes:  # the gripper cameras see the hand up close
        simplify_meshes(model, cell=MESH_CELL_PIXELS / image_size)


def simplify_meshes(model, cell: float) -> None:
    """Vertex clustering of every mesh, for drawing: each face is re-indexed to one vertex per ``cell``-sized
    cube (metres, in the mesh's frame) and the faces that collapse are dropped. Only what is drawn changes:
    the vertices, and so the compiled inertias and the convex hulls that collisions use, stay as they are
    (the tests check that a simplified episode's states are bit-identical)."""
    for mesh in range(model.nmesh):
        vert, face = model.mesh_vertadr[mesh], model.mesh_faceadr[mesh]
        faces = slice(face, face + model.mesh_facenum[mesh])
        cells = np.floor(model.mesh_vert[vert : vert + model.mesh_vertnum[mesh]] / cell).astype(np.int64)
        _, first, which = np.unique(cells, axis=0, return_index=True, return_inverse=True)
        corners = first[which.ravel()][model.mesh_face[faces]]  # each corner moved to its cell's vertex
        ordered = np.sort(corners, axis=1)
        # faces whose three corners stay apart, one for each triple of vertices
        whole = np.flatnonzero((ordered[:, 0] != ordered[:, 1]) & (ordered[:, 1] != ordered[:, 2]))
        kept = np.sort(whole[np.unique(ordered[whole], axis=0, return_index=True)[1]])
        normals, texcoords = model.mesh_facenormal[faces][kept], model.mesh_facetexcoord[faces][kept]
        model.mesh_face[face : face + len(kept)] = corners[kept]
        model.mesh_facenormal[face : face + len(kept)] = normals
        model.mesh_facetexcoord[face : face + len(kept)] = texcoords
        model.mesh_facenum[mesh] = len(kept)


def upright(image: np.ndarray, camera: str) -> np.ndarray:
    """The rendered ``(H, W, 3)`` image turned upright (what the collector stores and the env returns)."""
    return np.ascontiguousarray(image[::-1, ::-1]) if camera in UPSIDE_DOWN else image


def apply_appearance(model, base_rgba: np.ndarray, appearance: int) -> None:
    """Recolour every material: ``appearance < 0`` restores MetaWorld's look; ``k >= 0`` is the k-th
    variant (a fixed random tint per material, repeatable across processes)."""
    if appearance < 0:
        model.mat_rgba[:] = base_rgba
        return
    rng = np.random.default_rng(10_007 + appearance)
    tint = rng.uniform(0.45, 1.25, size=(len(base_rgba), 3))
    model.mat_rgba[:, :3] = np.clip(base_rgba[:, :3] * tint, 0.0, 1.0)
    model.mat_rgba[:, 3] = base_rgba[:, 3]


def camera_pose(model, camera: str) -> tuple[np.ndarray, np.ndarray]:
    """The model's pose of ``camera`` (position and quaternion, relative to its body): what
    ``apply_viewpoint`` restores."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    return model.cam_pos[cam].copy(), model.cam_quat[cam].copy()


def apply_viewpoint(model, camera: str, base_pose: tuple[np.ndarray, np.ndarray], viewpoint: int) -> None:
    """Move ``camera``: ``viewpoint < 0`` restores ``base_pose`` (MetaWorld's camera); ``k >= 0`` is the k-th
    variant, shifted by up to ``VIEWPOINT_SHIFT`` metres a world axis and turned by up to
    ``VIEWPOINT_TILT_DEGREES`` (a fixed random offset per k, repeatable across processes). It takes effect at
    the next ``mj_forward`` (every reset and step)."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    pos, quat = base_pose
    if viewpoint < 0:
        model.cam_pos[cam], model.cam_quat[cam] = pos, quat
        return
    rng = np.random.default_rng(20_011 + viewpoint)
    axis = rng.normal(size=3)
    half_angle = np.deg2rad(rng.uniform(-VIEWPOINT_TILT_DEGREES, VIEWPOINT_TILT_DEGREES)) / 2
    turn = np.concatenate([[np.cos(half_angle)], np.sin(half_angle) * axis / np.linalg.norm(axis)])
    model.cam_pos[cam] = pos + rng.uniform(-VIEWPOINT_SHIFT, VIEWPOINT_SHIFT, 3)
    mujoco.mju_mulQuat(model.cam_quat[cam], quat, turn)  # turned in the camera's own frame
