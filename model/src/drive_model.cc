// DriveModel::StateJacobian: the chain rule over the hand-derived partials
// of the physics parts, composed exactly as DriveModel::Derivatives composes
// their values.
#include "hsd/model/drive_model.h"

namespace hsd {

void DriveModel::StateJacobian(const DriveParts<double>& parts, const double* x,
                               double u_raw, double /*force*/,
                               double supply_pressure, Jacobian* jac,
                               SupplyCoupling* supply) {
  const double a1 = parts.cap.area();
  const double a2 = parts.rod.area();
  const double kw1 = parts.leakage.internal_conductance();
  const double kw2 = parts.leakage.external_conductance();
  const double m = parts.load_mass;

  const double xp = x[kXp], vp = x[kVp], p1 = x[kP1], p2 = x[kP2];
  const double xs = x[kXs], vs = x[kVs];

  const physics::ValveLinearization<double> q =
      parts.valve.Linearize(p1, p2, xs, supply_pressure);
  const std::array<double, 2> inflow =
      NetInflows(q.q1, q.q2, parts.leakage.Internal(p1, p2),
                 parts.leakage.External(p2), a1, a2, vp);
  const auto c1 = parts.cap.Linearize(parts.cap.Volume(xp), p1, inflow[0]);
  const auto c2 = parts.rod.Linearize(parts.rod.Volume(xp), p2, inflow[1]);
  const auto fr = parts.friction.Linearize(vp, p1, p2);
  const auto st = parts.stops.Linearize(xp, vp);
  const auto sp = parts.spool.Linearize(xs, vs, u_raw);

  for (auto& row : *jac) row.fill(0.0);
  auto& j = *jac;
  j[kXp][kVp] = 1.0;

  // m_p a = A1 p1 - A2 p2 - F_tc - F + F_stop.
  j[kVp][kXp] = st.d_position / m;
  j[kVp][kVp] = (-fr.d_velocity + st.d_velocity) / m;
  j[kVp][kP1] = (a1 - fr.d_pressure) / m;
  j[kVp][kP2] = (-a2 - fr.d_pressure) / m;

  // The inflow of chamber 1 is Q1 - A1 v_p - Q_w1.
  j[kP1][kXp] = c1.d_position;
  j[kP1][kVp] = c1.d_inflow * -a1;
  j[kP1][kP1] = c1.d_inflow * (q.dq1_dp1 - kw1) + c1.d_pressure;
  j[kP1][kP2] = c1.d_inflow * kw1;
  j[kP1][kXs] = c1.d_inflow * q.dq1_dxs;

  // The inflow of chamber 2 is -Q2 + A2 v_p + Q_w1 - Q_w2.
  j[kP2][kXp] = c2.d_position;
  j[kP2][kVp] = c2.d_inflow * a2;
  j[kP2][kP1] = c2.d_inflow * kw1;
  j[kP2][kP2] = c2.d_inflow * (-q.dq2_dp2 - kw1 - kw2) + c2.d_pressure;
  j[kP2][kXs] = c2.d_inflow * -q.dq2_dxs;

  j[kXs][kVs] = 1.0;
  j[kVs][kXs] = sp.d_position;
  j[kVs][kVs] = sp.d_velocity;

  if (supply == nullptr) return;
  // The supply pressure feeds edge P -> A (x_s >= 0) or P -> B.
  *supply = SupplyCoupling{};
  supply->column[kP1] = c1.d_inflow * q.dq1_dps;
  supply->column[kP2] = c2.d_inflow * -q.dq2_dps;
  // Q_P = Q1 (x_s >= 0) or -Q2: its partials, then the sag's chain rule.
  const auto sg = parts.supply.Linearize(supply_pressure, q.supply_flow);
  const bool extend = xs >= 0.0;
  supply->row[kP1] = extend ? sg.d_flow * q.dq1_dp1 : 0.0;
  supply->row[kP2] = extend ? 0.0 : sg.d_flow * -q.dq2_dp2;
  supply->row[kXs] = sg.d_flow * (extend ? q.dq1_dxs : -q.dq2_dxs);
  // p_s also drives Q_P through the drop across the P edge.
  supply->diagonal =
      sg.d_pressure + sg.d_flow * (extend ? q.dq1_dps : -q.dq2_dps);
}

}  // namespace hsd
