/* The C entry point of the hub description's generated kernels (flexbeam.hub, backend "c").
 *
 * flexbeam.cbackend compiles it after generated/eom_hub_<letters>.c (which defines fb_rhs_into with
 * the hub integrals). flexbeam.hub.HubModel assembles the appendages (θ + α_k) in Python and hands
 * the assembled system to SciPy's solvers: only the per-appendage M and f are computed here.
 */
#define FB_ABI 5

typedef struct {
    long na, nb, n;
    double Mb, J0;
    const double *Sxpsi, *Sxphi, *Mpsipsi, *Mpsiphi, *Mphiphi, *Rphiphi, *G, *Kpsi, *Kphi, *Dpsi, *Dphi, *Jphi, *Jphiphi;
    double S0;
    const double *Spsi, *Sphi, *Cmean;
    double Mh, Jh;
} fb_hub_model;

long fb_abi(void) { return FB_ABI; }

/* M (n x n) and f (n) of one appendage in its local coordinates (x_b, y_b, θ + α, q, η). */
long fb_hub_rhs(const fb_hub_model *P, const double *nu, const double *nud, double *M, double *f) {
    fb_rhs_into((int)P->na, (int)P->nb, nu, nud, P->Mb, P->J0, P->Sxpsi, P->Sxphi, P->Mpsipsi, P->Mpsiphi,
                P->Mphiphi, P->Rphiphi, P->G, P->Kpsi, P->Kphi, P->Dpsi, P->Dphi, P->Jphi, P->Jphiphi, P->S0, P->Spsi, P->Sphi, P->Cmean, P->Mh, P->Jh,
                M, f);
    return 0;
}
