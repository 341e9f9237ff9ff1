/* mac runtime part of closed_chain: A^-1 in closed form and the per-arm block systems.
 *
 * lin gives A^-1 (blockdiag(I, E(e))) and a conditioning estimate of A (MAC_A_INVERSE): the tick
 * multiplies by A^-1 and factors A only below the singular threshold, damped as any
 * ill-conditioned A.  With the internal-wrench law (MAC_NBLK > 0) lin also gives each arm's
 * system K_j x_j = P_j w + c_j (its joint accelerations and the grasp's share of the object
 * wrench, 000 eq. 12), solved by LU (by LDL' where K_j = J J', MAC_KSPD) between the
 * decoupling solve and the input map u.  Fills slots of csrc/mac_linearizing.inc
 * (mac.laws.protocol.Law.runtime). */

/*@ lin_results */
#if MAC_NBLK
  res[k++] = w->K;
  res[k++] = w->P;
  res[k++] = w->c;
#endif
  res[k++] = w->Ainv;
  res[k++] = &w->cond; /* the conditioning estimate of A */

/*@ lin_finite */
  ok &= mac_finite_sum(w->Ainv, MAC_NY * MAC_NW) & mac_finite(&w->cond, 1);
#if MAC_NBLK
  ok &= mac_finite_sum(w->K, MAC_NBLK * MAC_NY * MAC_NY) & mac_finite_sum(w->P, MAC_NBLK * MAC_NY * MAC_NY) &
        mac_finite_sum(w->c, MAC_NBLK * MAC_NY);
#endif

/*@ factor_system_begin */
#if MAC_NBLK /* (a closed-form A^-1 without block systems factors nothing) */

/*@ factor_system_end */
#endif

/*@ factor */
  /* lin gave A^-1 in closed form (closed chain: blockdiag(I, E(e))) and, in w->cond, the
   * conditioning estimate of A (cos of the object pitch): only below the threshold is A
   * factored, damped as any ill-conditioned A */
  (void)b;
  singular = w->dsingular[0] = !(w->cond >= (mac_real)MAC_SINGULAR_THRESHOLD);
  if (singular) mac_damp_system(w->A, MAC_NW, w->cond, w->G, w->piv);

/*@ factor_more */
#if MAC_NBLK
  {
    int j;
    mac_real c;
    for (j = 0; j < MAC_NBLK; ++j) {
      w->ksingular[j] = mac_factor_system(w->K + j * MAC_NY * MAC_NY, MAC_NY, MAC_KSPD(j),
                                          w->KF + j * MAC_NY * MAC_NY, w->kpiv + j * MAC_NY, &c);
      if (!(c >= w->cond)) w->cond = c; /* the worst system solved this tick (NaN: NaN) */
      singular |= w->ksingular[j];
    }
  }
#endif

/*@ apply_inverse */
  if (!w->dsingular[0]) {
    int i, k;
    for (k = 0; k < MAC_NW; ++k) {
      mac_real s = 0;
      for (i = 0; i < MAC_NY; ++i) s += w->Ainv[MAC_IDX(k, i, MAC_NW)] * x[i];
      wv[k] = s;
    }
    return;
  }

/*@ output_locals */
#if MAC_NBLK
  int i, j, l;
#endif

/*@ output_blocks */
#if MAC_NBLK
  for (j = 0; j < MAC_NBLK; ++j) {
    const mac_real *Pj = w->P + j * MAC_NY * MAC_NY;
    mac_real rhs[MAC_NY];
    for (i = 0; i < MAC_NY; ++i) {
      mac_real s = w->c[j * MAC_NY + i];
      for (l = 0; l < MAC_NY; ++l) s += Pj[MAC_IDX(i, l, MAC_NY)] * wv[l];
      rhs[i] = s;
    }
    mac_apply_system(w->K + j * MAC_NY * MAC_NY, MAC_NY, w->KF + j * MAC_NY * MAC_NY, w->kpiv + j * MAC_NY,
                     w->ksingular[j], rhs, w->x + j * MAC_NY);
  }
#endif

/*@ output_args */
#if MAC_NBLK
  arg[k++] = w->x;
  arg[k++] = w->K;
  arg[k++] = w->P;
#endif
