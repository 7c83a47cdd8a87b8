# Runs the repository's own action (action.yml) on lists NumPy wrote: correct pairs pass.
name: action
on: [push, pull_request]
jobs:
  check-lists:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - id: check
        uses: ./
        with:
          points: tests/fixtures/npy/points.npy
          lists: tests/fixtures/npy/pairs-ordered.npy
          radius: "0.125"
      - run: grep -q '"status": "identical"' "${{ steps.check.outputs.report }}"
