"""Checks shared by the deforming operators' tests (twist, bend): whether a distance bound
is safe to step by, and whether the raw child value would not be."""
import numpy as np


def ball_samples(rng, pts, radii):
    """One random point in the ball of each radius around each point."""
    u = rng.normal(size=pts.shape)
    u *= (rng.uniform(size=(len(pts), 1)) ** (1 / 3)) / np.linalg.norm(u, axis=1, keepdims=True)
    return pts + u * radii[:, None]


def assert_no_surface_within(field, pts, got, rng, rounds: int = 40, tol: float = 1e-5):
    """No sign change of ``field`` (the deformed shapes' own field, whose zero set is the
    surface) within the returned distances (shrunk by ``tol``), by sampling their balls."""
    f0 = field(pts)
    for _ in range(rounds):
        f = field(ball_samples(rng, pts, np.maximum(np.abs(got) - tol, 0.0)))
        crossed = (np.sign(f) != np.sign(f0)) & (np.abs(f0) > tol) & (np.abs(f) > tol)
        assert not crossed.any(), pts[crossed][:3]


def raw_value_overstates(field, pts, rng, rounds: int = 40) -> bool:
    """Whether the field's raw value, used as a step, would reach the surface from some
    point (what the operator's step scale guards against)."""
    raw = field(pts)
    crossed = np.zeros(len(pts), bool)
    for _ in range(rounds):
        u = rng.normal(size=pts.shape)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        crossed |= (np.sign(field(pts + u * np.abs(raw)[:, None] * 0.999)) != np.sign(raw)) & (np.abs(raw) > 1e-3)
    return bool(crossed.any())


def deformed_field(node, turn):
    """The deformed shapes' own field (its zero set is the surface, its values are not
    distances): the children at ``o + s R turn(q)``, q = R^T (p - o) / s the point in the
    block's frame and ``turn(q, k)`` the operator's turned-back point for its rate k."""
    import reference_sdf

    o, m, s, k = (np.array(node.params[0:3]), np.array(node.params[3:12]).reshape(3, 3),
                  node.params[12], node.params[13])

    def field(p):
        q = (p - o) @ m / s
        return reference_sdf._children(node, o + (turn(q, k) @ m.T) * s)
    return field
