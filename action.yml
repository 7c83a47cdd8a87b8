name: neighbench check --lists
description: >-
  Checks a neighbour search's lists against the exact reference d^2 <= h^2 on the points as
  given: identical or boundary passes, different fails the step (exit 1), bad input exit 2.
inputs:
  points:
    description: The point file (CSV with columns x, y, z; .npy of shape (N, 3) or a record array with fields x, y, z, or a .npz holding either; legacy or XML VTK, uncompressed or zlib; PLY; XYZ; a LAMMPS dump or data file, in atom-id order).
    required: true
  lists:
    description: The candidate lists (CSV pairs i,j; .npy pairs of shape (M, 2); CSR as .npz or JSON; a LAMMPS dump local of pairs of atom ids, with the points as a LAMMPS dump). Lists in which every particle names itself are read with those entries dropped.
    required: true
  radius:
    description: The support radius h, as your search used it.
    required: true
  precision:
    description: The arithmetic your search used, f32 or f64 (sets the band of undecidable pairs).
    required: false
    default: f64
  report:
    description: Where to write the JSON report.
    required: false
    default: neighbench-check.json
outputs:
  report:
    description: The path of the JSON report.
    value: ${{ steps.check.outputs.report }}
runs:
  using: composite
  steps:
    - id: check
      shell: bash
      env:
        NEIGHBENCH_ACTION_PATH: ${{ github.action_path }}
        NEIGHBENCH_POINTS: ${{ inputs.points }}
        NEIGHBENCH_LISTS: ${{ inputs.lists }}
        NEIGHBENCH_RADIUS: ${{ inputs.radius }}
        NEIGHBENCH_PRECISION: ${{ inputs.precision }}
        NEIGHBENCH_REPORT: ${{ inputs.report }}
      run: bash "$NEIGHBENCH_ACTION_PATH/action/check-lists.sh"
