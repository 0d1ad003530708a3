"""Deployment to two real iiwa arms over LCM (drake-iiwa-driver protocol) and a fake station
that speaks the same protocol."""
