"""The push-out operator (pig): the minimiser of (mino)-(const3) by SQP, and its linearised dual (410)."""
