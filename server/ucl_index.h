// The Upper Credible Limit index of Reverdy, Srivastava and Leonard:
// Q_i(t) = mu_i(t) + sigma_i(t) * PhiInverse(1 - 1/(K t)), K = sqrt(2 pi e), t = 1, 2, ... on the reward.
#pragma once

namespace gaitopt::server {

// The standard normal quantile: x with Phi(x) = p, for p in (0, 1). Acklam's rational approximation
// refined by one Halley step on erfc, accurate to about 1e-15 relative.
double InverseNormalCdf(double p);

// PhiInverse(1 - 1/(K t)) with K = sqrt(2 pi e); requires t >= 1.
double UclQuantile(int t);

// The weight of the exploration term at step t of a study with horizon H: max(0, (H - t + 1) / H), which
// falls from 1 at the first ask to 1/H at the H-th and is 0 after it; 1 at every step when H is 0 (the
// paper's index). Requires t >= 1 and H >= 0.
double UclHorizonWeight(int t, int horizon);

}  // namespace gaitopt::server
