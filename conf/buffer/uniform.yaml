kind: uniform
size: 200_000
