"""``part-classifier``: classify the part, then copy its nearest neighbour of that class.

The seed paper's second row: a multiclass SVM on point-cloud features (local
shape, curvature histogram, point distribution:
:func:`~robobarista_core.learning.models.common.shape_features.shape_descriptor`)
predicts the part's class (handle, knob, ...); the nearest training part *of that
class* in the same (standardised) feature space gives the trajectory: the crowd
consensus of that training task. It uses no language, which is the point of the
baseline: knowing the class of a part does not say how to operate it.

The SVM is scikit-learn's ``SVC`` (RBF kernel, libsvm) after a ``StandardScaler``;
``C`` and the kernel width are chosen by ``GridSearchCV`` with folds by object
(``GroupKFold``) inside the training data.
"""
