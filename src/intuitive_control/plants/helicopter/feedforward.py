"""The feedforward of seed Eq. 8.3: the motor voltages that cancel gravity and the coupling.

::

    u_ff = [[K_pp, K_py], [K_yp, K_yy]]^-1 [ m l^2 psi'^2 sin(theta) cos(theta) + m g l cos(theta),
                                            -m l^2 theta' psi' sin(theta) cos(theta) ]

With ``u = u_ff + [v1, 0]`` the pitch axis of Eq. 8.2 follows the reduced model of Eq. 8.4
(:meth:`~.model.HelicopterConstants.pitch_model`). This is control, not sensing: the rig's
real-time loop evaluates it on what its sensors read (:class:`~.loop.RealTimeLoop`), the exact
linearization on the true state (:class:`~.rig.FeedforwardPitchRig` with
``feedforward="true"``).
"""

from __future__ import annotations

from math import cos, sin

from .model import HelicopterConstants

__all__ = ["feedforward_of", "feedforward_voltages"]


def feedforward_voltages(
    constants: HelicopterConstants, theta: float, theta_dot: float, psi_dot: float
) -> tuple[float, float]:
    """Feedforward voltages ``u_ff = (V_p, V_y)`` of Eq. 8.3.

    Parameters
    ----------
    constants : HelicopterConstants
        Physical constants of Eq. 8.2.
    theta : float
        Pitch (rad).
    theta_dot, psi_dot : float
        Pitch and yaw rates (rad/s).

    Returns
    -------
    tuple of float
        Pitch and yaw motor voltages (V).
    """
    return feedforward_of(constants)(theta, theta_dot, psi_dot)


def feedforward_of(constants: HelicopterConstants):
    """:func:`feedforward_voltages` of ``constants`` as a function of ``(theta, theta_dot,
    psi_dot)``, its constant products made once (the same floats: each is the leading factor
    of its product).

    Parameters
    ----------
    constants : HelicopterConstants
        Physical constants of Eq. 8.2.

    Returns
    -------
    callable
        ``(theta, theta_dot, psi_dot) -> (V_p, V_y)``.
    """
    m, l_cm = constants.m, constants.l_cm
    ml2, mgl = m * l_cm * l_cm, m * constants.g * l_cm
    K_pp, K_py, K_yp, K_yy = constants.K_pp, constants.K_py, constants.K_yp, constants.K_yy
    det = K_pp * K_yy - K_py * K_yp

    def voltages(theta: float, theta_dot: float, psi_dot: float) -> tuple[float, float]:
        s, c = sin(theta), cos(theta)
        ml2sc = ml2 * s * c
        tau_p = ml2sc * psi_dot * psi_dot + mgl * c
        tau_y = -ml2sc * theta_dot * psi_dot
        return ((K_yy * tau_p - K_py * tau_y) / det, (-K_yp * tau_p + K_pp * tau_y) / det)

    return voltages
