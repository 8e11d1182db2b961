"""Import shim for LeRobot's plugin discovery.

LeRobot 0.6.1 (``register_third_party_plugins``) imports every installed distribution whose name starts with
``lerobot_policy_`` as a module of the same name. Importing this module registers SC-VLA's policy config
(``--policy.type=scvla``) and its SAPIEN env config (``--env.type=sapien_articulated``) with LeRobot.
"""

from lerobot_scvla.registry import register_all

register_all()

__all__ = ["register_all"]
