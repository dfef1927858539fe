# GitHub Actions: one job per shard (a matrix), then a merge job on a fresh runner that checks
# out the repository (for the manifest: merge proves the shards current against it) and
# downloads every shard artefact. Exit 1 of a shard (some routes failed, the folder is complete)
# passes the step; the merge job runs whatever the shards' outcome (if: always()).
name: nightly-portfolio
on: { schedule: [{ cron: "0 1 * * *" }], workflow_dispatch: {} }
jobs:
  shard:
    strategy: { fail-fast: false, matrix: { shard: [0, 1, 2, 3] } }
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - run: routes2report portfolio nightly/portfolio.toml --shard ${{ matrix.shard }}/4 --out shard-${{ matrix.shard }} || test $? -eq 1
      - uses: actions/upload-artifact@v4
        with: { name: "shard-${{ matrix.shard }}", path: "shard-${{ matrix.shard }}" }
  merge:
    needs: shard
    if: always()
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/download-artifact@v4
      - run: routes2report merge shard-0 shard-1 shard-2 shard-3 --manifest nightly/portfolio.toml --out portfolio || test $? -eq 1
      - uses: actions/upload-artifact@v4
        with: { name: portfolio, path: portfolio }
