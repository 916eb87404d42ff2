"""``lssvm-kinematic``: a latent structured SVM whose latent variable is the part's joint.

How a part is operated depends on its kinematic structure. The latent variable
h = (type, centre, axis) with type ∈ {revolute, prismatic, fixed} is never
labelled; it is inferred from the point cloud p and the trajectory τ:

- the trajectory's *operating segment* (the waypoints where it holds the part, else
  the contiguous run nearest the part) is fitted as a rotation about an axis
  (the relative rotation of the gripper, or else a circle through the positions;
  centre by least squares on t_k − c = R_k (t_s − c)), and as a line (principal
  direction of the positions): :func:`fit_motion`;
- candidate axes are the fitted one and the point cloud's principal directions and
  part-frame axes; :func:`fit_joint` is the geometric best guess (no learning), used
  to initialise the latent variables of the ground truth.

Joint features: those of the ``ssvm`` baseline (x(p, l) ⊗ ψ(τ)) plus, for the latent
type only, a type prior from x(p, l), the goodness of fit of τ's motion to that joint
(sweep, residual, alignment of the candidate axis with the fitted one, distance of the
centre from the part's points, verticality of the axis) and a bias per axis source.
Score of a pool trajectory: w·φ maximised over h. Training: CCCP alternation (impute
h for each ground truth by argmax, then solve the SSVM with loss-augmented inference
over pool × latent; Yu & Joachims 2009), DTW-MT as the loss. CCCP starts from the
``ssvm`` baseline's solution (same λ grid, same steps; latent weights 0, the first
round's truths imputed by the geometric fit), and λ and the number of rounds (0: the
SSVM itself) are chosen together by the SSVM's inner CV by object, and a latent round
is kept only where that CV says it beats the best SSVM clearly (a max-T sign-flip test
over the grid's latent candidates, :func:`validation.clearly_better`): the best of nine
noisy inner-CV means wins by a hair often enough by chance. (Trained from zero with its own
smaller λ grid, the latent SSVM was worse than the SSVM: the geometric joint types the
first round fixes for the truths are noisy on crowd demonstrations, whose gripper turns
by about 10° (median) while pressing or sliding, above the 8° that makes a fit
revolute, so that round learns from wrong latent joints.)
"""
