"""Reusable BT leaves (perceive, choose_placement, plan_grasp, regrasp_if_singular, place, verify, recover)
and the algorithms behind them (motion planning, perception). Skills reach hardware only through drivers."""
