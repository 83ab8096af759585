"""Text and page output of the validation."""

from __future__ import annotations

import html

from ..report.io import write_atomic


def format_validation(result) -> str:
    """Table-2-like text: case, activity, predicted, measured, HARSIM, error; metrics."""
    m = result.main_model
    lines = [f"L4/L5 intradiscal pressure, {m} model (MPa)",
             f"{'case':>4}  {'activity':<58}{'pred.':>7}{'meas.':>7}{'HARSIM':>8}{'error':>8}"]
    for r in result.cases.itertuples():
        pred = getattr(r, f"pred_{m}_MPa")
        lines.append(f"{r.case:>4}  {r.activity[:57]:<58}{pred:7.2f}{r.measured_MPa:7.2f}"
                     f"{r.harsim_MPa:8.2f}{pred - r.measured_MPa:8.2f}")
    lines += ["", f"{'model':<16}{'MAE':>8}{'RMSE':>8}{'r':>8}   (MPa, against measured)"]
    for name, v in result.metrics.items():
        lines.append(f"{name:<16}{v['mae_MPa']:8.3f}{v['rmse_MPa']:8.3f}{v['r']:8.3f}")
        if "loo_mae_MPa" in v:
            lines.append(f"{'  leave-one-out':<16}{v['loo_mae_MPa']:8.3f}"
                         f"{v['loo_rmse_MPa']:8.3f}{v['loo_r']:8.3f}")
    c = result.calibration
    lines += ["", f"calibrated model: IDP = k (N + |M|/d) / A with k = {c['k']:.3f}, "
                  f"d = {100 * c['moment_arm_m']:.2f} cm, A = {c['area_m2'] * 1e6:.0f} mm² "
                  f"(k and d fitted on {c['fitted_on']})"]
    if result.table3 is not None:
        t = result.table3
        lines += ["", "case 2 against the paper's Table 3 (ours / paper)",
                  f"{'level':<9}{'axial N':>16}{'shear N':>16}{'moment Nm':>16}{'IDP MPa':>14}"]
        for r in t.itertuples():
            lines.append(f"{r.level:<9}{r.axial_N:8.0f}/{r.paper_axial_N:<7.0f}"
                         f"{r.shear_N:8.0f}/{r.paper_shear_N:<7.0f}"
                         f"{r.moment_Nm:8.1f}/{r.paper_moment_Nm:<7.1f}"
                         f"{r.idp_MPa:7.2f}/{r.paper_idp_MPa:<6.2f}")
    if result.thoracic is not None:
        th = result.thoracic
        lines += ["", f"thoracic case ({th['title']}): peak thoracic IDP "
                      f"{th['peak_thoracic_MPa']:.2f} MPa at {th['level']}, measured "
                      f"{th['measured_MPa']:.2f} MPa (Polga et al. 2004): "
                      f"{100 * th['relative_error']:+.0f} %"]
        lines.append("  Table 4 (HARSIM): " + ", ".join(
            f"{r['level']} {r['idp_MPa']:.2f}/{r['paper_idp_MPa']:.2f}" for r in th["table4"]))
    return "\n".join(lines)


def write_validation_report(result, path) -> None:
    """The comparison as a plain page (written atomically)."""
    text = html.escape(format_validation(result))
    write_atomic(path, "<!DOCTYPE html><html><head><meta charset='utf-8'><title>harsim_opt "
                       f"validation</title></head><body><pre>{text}</pre></body></html>")
