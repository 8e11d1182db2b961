"""The SC-VLA policy: ``configuration_scvla`` / ``modeling_scvla`` / ``processor_scvla``, LeRobot-style."""
