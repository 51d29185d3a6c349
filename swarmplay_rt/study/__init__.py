"""The paper's user study: its seven questions, the survey records, the statistics and the report.

- `questions`: the seven metrics with the paper's wording and anchors;
- `records`: the survey record format (the contracts of docs/ARCHITECTURE.md), its validation and a reader;
- `stats`: the statistics of `swarmplay study` (scipy, statsmodels; the `study` extra);
- `report`: the text and CSV output; `plot`: the Likert chart (matplotlib; the `plot` extra);
- `assign`: study mode's balanced, seeded assignment of participants to groups.
"""
