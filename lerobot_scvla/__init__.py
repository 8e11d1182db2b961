"""lerobot_scvla: SC-VLA, a self-correcting vision-language-action policy, as a LeRobot extension."""

__version__ = "0.2.0"
