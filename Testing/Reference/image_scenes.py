"""The image reference scenes (issue 13, "the image too"): RTE Volume Render's image against an
independent path tracer, Mitsuba 3 (`volpath`), at the same camera, medium and light.

One definition serves both sides:
  * the generator (`mitsuba_images.py`, run with a Python that has `mitsuba` and numpy; the
    cloud's medium is first exported from RTE Scene by pvbatch, `export_cloud.py`) renders
    each scene with Mitsuba and writes Testing/Data/Mitsuba/<name>.npz: the medium itself
    (so the check feeds the solver exactly that medium), the light, the camera and Mitsuba's
    images;
  * the check (Testing/Python/test_mitsuba_images.py, pvbatch) runs this project's pipeline on
    the stored medium and compares its `Radiance` with Mitsuba's.

Scenes (world units = voxels; lattice point (i, j, k) at origin + (i, j, k) * spacing; the
medium fills the box of the lattice points +- half a spacing, where this project's renderer and
Mitsuba's trilinear grid volume interpolate the same point values):
  * sphere_g0, sphere_g06: a sphere of radius 10 in a 32^3 grid, sigma_t 0.5 per voxel (a mean
    free path of 2 voxels, 20 across), albedo 0.9, g 0 and 0.6, lit from outside by one point
    light (so the image shows the terminator);
  * cube_g0: the same medium filling the whole 32^3 box (sigma_t 0.5, albedo 0.9, g 0), lit
    from outside a face: no medium boundary inside the grid, so both renderers see exactly the
    same medium and the comparison isolates the light transport;
  * cloud: RTE Scene's Cloud at 64 x 64 x 32 (albedo 0.97, g 0.6), its suggested light.
  * sphere_inside: a thin sphere (radius 10, sigma_t 0.2 per voxel: a mean free path of 5 voxels,
    4 across; albedo 0.9, g 0) with the light inside it, off the lattice: the regime where the
    12 lattice directions show ray effects around a point light (issue 13).

Camera: a pinhole at `eye` looking at `target` with `up`, vertical view angle `fov` degrees,
W x H pixels. This project's image has row 0 at the bottom (VTK), Mitsuba's at the top: the
generator stores Mitsuba's rows flipped, bottom first.
"""
import numpy as np

W, H = 96, 72

SCENES = ("sphere_g0", "sphere_g06", "cube_g0", "cloud", "sphere_inside")


def sphere(g):
    n = 32
    c = np.array([15.5, 15.5, 15.5])
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    inside = (x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2 <= 10.0 ** 2
    sigma_t = np.where(inside, 0.5, 0.0).astype(np.float32)
    return dict(
        sigma_t=sigma_t,
        albedo=np.full_like(sigma_t, 0.9),
        anisotropy=np.full_like(sigma_t, g),
        spacing=np.array([1.0, 1.0, 1.0]), origin=np.array([0.0, 0.0, 0.0]),
        light=np.array([2.0, 3.0, 27.0]), power=2000.0,
        eye=np.array([15.5, -70.0, 25.0]), target=c, up=np.array([0.0, 0.0, 1.0]), fov=24.0)


def scene(name, cloud=None):
    """The scene's dictionary; `cloud` is the dictionary export_cloud.py wrote (the medium of
    RTE Scene's Cloud), needed for "cloud" only."""
    if name == "sphere_g0":
        return sphere(0.0)
    if name == "sphere_g06":
        return sphere(0.6)
    if name == "cube_g0":
        s = sphere(0.0)
        s["sigma_t"][:] = 0.5
        s["light"] = np.array([-6.0, 3.0, 27.0])
        return s
    if name == "sphere_inside":
        s = sphere(0.0)
        s["sigma_t"][s["sigma_t"] > 0] = 0.2
        s["light"] = np.array([12.3, 14.1, 17.6])
        s["power"] = 300.0
        return s
    if name == "cloud":
        if cloud is None:
            raise ValueError("the cloud scene needs the medium export_cloud.py wrote")
        s = dict(cloud)
        n = np.array(s["sigma_t"].shape[::-1])  # nx, ny, nz
        lo = s["origin"] - 0.5 * s["spacing"]
        hi = s["origin"] + (n - 0.5) * s["spacing"]
        centre = 0.5 * (lo + hi)
        size = hi - lo
        s["target"] = centre
        s["eye"] = centre + np.array([0.35, -1.0, 0.45]) * 1.5 * float(size.max())
        s["up"] = np.array([0.0, 0.0, 1.0])
        s["fov"] = 30.0
        return s
    raise ValueError("unknown image scene %r (known: %s)" % (name, ", ".join(SCENES)))


def box(s):
    """The medium's box (lo, hi) in world coordinates."""
    n = np.array(s["sigma_t"].shape[::-1], dtype=float)
    lo = s["origin"] - 0.5 * s["spacing"]
    return lo, lo + n * s["spacing"]
