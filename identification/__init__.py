"""Identification experiments and estimators (section 2.4 of the paper).

Nothing is implemented here yet: the experiments that recover Table I from
the twin's encoders and motor forces are the subject of the identification
issue.
"""
