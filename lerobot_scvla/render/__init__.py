"""Finding a Vulkan render device for SAPIEN (hardware, or the lavapipe software driver)."""
