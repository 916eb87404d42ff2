"""What several model families share: point-cloud descriptors (open3d) and the torch
toolkit of the neural models. Not a model folder; nothing is imported here."""
