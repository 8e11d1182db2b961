"""Stage ``doctor``: the set-up checks of ``scvla-doctor``; stops the run when a required one fails."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot_scvla.doctor import format_report, run_checks
from lerobot_scvla.pipeline.console import echo
from lerobot_scvla.pipeline.stage import RunContext, relative, stage


@dataclass
class DoctorStageConfig:
    """Flags of the doctor stage.

    Attributes:
        render_timeout: seconds allowed for the render-device probe.
    """

    render_timeout: float = 180.0


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    device = str(result.get("render_device", "")).split(":")[0]
    warned = result.get("warnings") or []
    notes = f"; {len(warned)} warning(s) ({', '.join(warned)})" if warned else ""
    return f"all required checks passed, render on {device}{notes}: {relative(result['report'], ctx)}"


@stage("doctor", order=10, headline=_headline)
def run(cfg: DoctorStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Check Python, LeRobot, torch, SAPIEN, the plugin and the render device."""
    checks = run_checks(render=True, render_timeout=cfg.render_timeout)
    report = format_report(checks)
    print(report)
    path = ctx.stage_dir("doctor") / "report.txt"
    path.write_text(report + "\n")
    failed = [c.name for c in checks if not c.ok and c.required]
    if failed:
        echo(report)  # the fix lines belong on the console
        raise SystemExit(f"set-up checks failed ({failed}); see the fix lines above.")
    render = next(c for c in checks if c.name == "render")
    warned = [c.name for c in checks if not c.ok]
    return {"render_device": render.detail, "warnings": warned, "report": str(path)}
