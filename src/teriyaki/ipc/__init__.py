"""The IPC 2023 learning track's two entry points: `learn` (training tasks -> domain knowledge file)
and `plan_task` (domain knowledge + task -> a validated plan file). Built on the relational model."""
