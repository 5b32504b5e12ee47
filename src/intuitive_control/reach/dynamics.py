"""The linear plant as ``hj_reachability`` dynamics; JAX is imported only when it is needed."""

from __future__ import annotations

import numpy as np

__all__ = ["INSTALL_HINT", "linear_dynamics", "require_jax"]

#: How to install what the Hamilton-Jacobi tubes need (JAX, ``hj_reachability``); the
#: message of the error raised when they are missing names it.
INSTALL_HINT = "pip install 'intuitive-control[reach]'"

_DYNAMICS_CLASS = None


def require_jax():
    """``(jax, jax.numpy, hj_reachability)``, or an ``ImportError`` with the install hint."""
    try:
        import hj_reachability as hj
        import jax
        import jax.numpy as jnp
    except ImportError as exc:
        raise ImportError(
            "Hamilton-Jacobi reach tubes need JAX, flax and hj_reachability, which are not "
            f"installed; install them with:  {INSTALL_HINT}"
        ) from exc
    return jax, jnp, hj


def linear_dynamics(A, B, u_lo, u_hi, dtype, tight=False):
    """``hj_reachability`` dynamics of ``xdot = A x + B u`` with the control maximizing ``H``.

    The class is made on first use (it derives from a class of ``hj_reachability``).

    Parameters
    ----------
    A, B : array_like
        Plant matrices.
    u_lo, u_hi : array_like
        Input box.
    dtype : jax.numpy dtype
        Precision of the solve.
    tight : bool, optional
        Bound ``|dH/dp|`` over the point's box of gradients, fixing the inputs whose
        switching function keeps its sign there (for local Lax-Friedrichs dissipation);
        otherwise the global bound ``|A x| + |B| max|u|``.
    """
    global _DYNAMICS_CLASS
    _, jnp, hj = require_jax()
    if _DYNAMICS_CLASS is None:

        class LinearDynamics(hj.ControlAndDisturbanceAffineDynamics):
            """``xdot = A x + B u``, ``u`` in a box; ``H = p'A x + max_u p'B u`` (bang-bang)."""

            def __init__(self, A, B, u_lo, u_hi, dtype, tight):
                A = np.asarray(A, dtype=float)
                B = np.asarray(B, dtype=float)
                lo = np.asarray(u_lo, dtype=float)
                hi = np.asarray(u_hi, dtype=float)
                self._key = (
                    A.tobytes(),
                    B.tobytes(),
                    lo.tobytes(),
                    hi.tobytes(),
                    A.shape,
                    B.shape,
                    str(jnp.dtype(dtype)),
                    bool(tight),
                )
                self.A = jnp.asarray(A, dtype)
                self.B = jnp.asarray(B, dtype)
                self._uc = jnp.asarray((lo + hi) / 2, dtype)
                self._uw = jnp.asarray((hi - lo) / 2, dtype)
                self._bw = jnp.asarray(np.abs(B) @ np.maximum(np.abs(lo), np.abs(hi)), dtype)
                self._n = A.shape[0]
                self._u_lo = jnp.asarray(lo, dtype)
                self._u_hi = jnp.asarray(hi, dtype)
                self._tight = bool(tight)
                zero = jnp.zeros(1, dtype)
                super().__init__(
                    "max",
                    "min",
                    hj.sets.Box(jnp.asarray(lo, dtype), jnp.asarray(hi, dtype)),
                    hj.sets.Box(zero, zero),
                )

            def open_loop_dynamics(self, state, time):
                return self.A @ state

            def control_jacobian(self, state, time):
                return self.B

            def disturbance_jacobian(self, state, time):
                return jnp.zeros((self._n, 1), self.A.dtype)

            def hamiltonian(self, state, time, value, grad_value):
                pb = grad_value @ self.B
                return grad_value @ (self.A @ state) + pb @ self._uc + jnp.abs(pb) @ self._uw

            def partial_max_magnitudes(self, state, time, value, grad_value_box):
                if not self._tight:
                    return jnp.abs(self.A @ state) + self._bw
                # |dH/dp_i| over the box of gradients: inputs whose switching function
                # p'b_j keeps its sign on the box are fixed at their bang-bang value
                lo, hi = grad_value_box.lo, grad_value_box.hi
                s_lo = jnp.minimum(lo[:, None] * self.B, hi[:, None] * self.B).sum(0)
                s_hi = jnp.maximum(lo[:, None] * self.B, hi[:, None] * self.B).sum(0)
                u_min = jnp.where(s_lo > 0, self._u_hi, self._u_lo)
                u_max = jnp.where(s_hi < 0, self._u_lo, self._u_hi)
                bu_lo = jnp.minimum(self.B * u_min, self.B * u_max).sum(1)
                bu_hi = jnp.maximum(self.B * u_min, self.B * u_max).sum(1)
                ax = self.A @ state
                return jnp.maximum(jnp.abs(ax + bu_lo), jnp.abs(ax + bu_hi))

            def __hash__(self):
                return hash(self._key)

            def __eq__(self, other):
                return type(other) is type(self) and other._key == self._key

        _DYNAMICS_CLASS = LinearDynamics
    return _DYNAMICS_CLASS(A, B, u_lo, u_hi, dtype, tight)
