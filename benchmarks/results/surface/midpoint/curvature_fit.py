"""The patch's curvature fit as a function of the surface (a probe, monkeypatched in):
every face that can hold a point within the fit's reach (centroid within reach plus the
largest centroid-corner distance), the faces that the reach's sphere cuts integrated
over their LEVEL-fold midpoint subdivision (the weight (1 - d^2/R^2)^2 has a jump in
its second derivative there: the 7-point rule's error is O(h^3) on those faces).
``install(level)`` replaces Surface.curvature; then run midpoint.py's loop."""
import numpy as np

from jaxmark.scheme.sampling import RULE_POINTS, RULE_WEIGHTS
from jaxmark.scheme.surface import layout


def _sub(level):
    b = np.eye(3)[None]
    for _ in range(level):
        a, c, d = b[:, 0], b[:, 1], b[:, 2]
        ac, cd, da = (a + c) / 2, (c + d) / 2, (d + a) / 2
        b = np.concatenate([np.stack(t, 1) for t in ((a, ac, da), (ac, c, cd), (da, cd, d), (ac, cd, da))])
    return b


def install(level=2):
    B = _sub(level)

    def curvature(self, c, e1, e2, nu, radius):
        idx = np.asarray(self.tree.query_ball_point(c, radius + np.sqrt(self.reach2)), dtype=np.int64)
        tri = self.vertices[self.faces[idx]]
        far = np.sqrt(np.max(np.sum((tri - c) ** 2, axis=2), axis=1))
        cut = far > radius  # the sphere may cut the face (or the face lies outside: weight 0)
        pts = [self.points[idx[~cut]].reshape(-1, 3)]
        pa = [self.point_area[idx[~cut]].ravel()]
        if cut.any():
            sub = np.einsum("sji,fid->fsjd", B, tri[cut]).reshape(-1, 3, 3)
            ar = 0.5 * np.linalg.norm(np.cross(sub[:, 1] - sub[:, 0], sub[:, 2] - sub[:, 0]), axis=1)
            pts.append(np.einsum("qj,tjd->tqd", RULE_POINTS, sub).reshape(-1, 3))
            pa.append((ar[:, None] * RULE_WEIGHTS[None]).ravel())
        d = np.concatenate(pts) - c
        w = np.maximum(1.0 - np.einsum("ij,ij->i", d, d) / radius**2, 0.0) ** 2 * np.concatenate(pa)
        t2 = (d @ e1) ** 2 + (d @ e2) ** 2
        return float(layout.paraboloid_curvature(w, t2, d @ nu)), idx

    layout.Surface.curvature = curvature
