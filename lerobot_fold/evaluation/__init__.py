"""Evaluation harnesses in the simulated workspace: Table I's cells and reference rows (`table_config`,
`table_cells`, `table_references`, `table_cache`, `table_backends`; counted and plotted in `table`,
written up in `table_report`), the main job's picture report (`main_job_report`), and the cost's
discrimination of correct and wrong imitations (`cost_curves`)."""
