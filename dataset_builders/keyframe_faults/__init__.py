"""``scvla-build-keyframe-faults``: perturbed keyframe demonstrations, labelled by the simulator."""
