"""Table 4.4 (thesis 4.7.3) and the benchmarks of the grasp package, as library code that the
scripts under ``scripts/`` call.

* :mod:`~oognet.evaluation.profiles`: the table's rows and the run profiles (sizes, budget);
* :mod:`~oognet.evaluation.checkpoint_cache`: trained models reused only when trained with
  the same settings;
* :mod:`~oognet.evaluation.inference`: one-image inference of each row and its validation
  scores;
* :mod:`~oognet.evaluation.rate_selection`: a learning rate kept on validation images;
* :mod:`~oognet.evaluation.table_4_4_setup` (options, dataset, budget),
  :mod:`~oognet.evaluation.table_4_4_training` (every model trained or loaded),
  :mod:`~oognet.evaluation.table_4_4` (scored, timed, assembled) and
  :mod:`~oognet.evaluation.table_4_4_report` (Markdown and figures): one run of the table;
* :mod:`~oognet.evaluation.dataset_hash`: which annotations and pixels a table was scored on;
* :mod:`~oognet.evaluation.seeds` and :mod:`~oognet.evaluation.seeds_report`: runs of the
  table that differ only in their seed, compared;
* :mod:`~oognet.evaluation.true_boxes` and :mod:`~oognet.evaluation.true_boxes_report`: a
  run's grasps on the true boxes (:mod:`oognet.model.grasp_probe`);
* :mod:`~oognet.evaluation.latency`: OOGNet against Faster R-CNN in time and memory;
* :mod:`~oognet.evaluation.evaluator_bench`: the evaluator and the scene generator timed;
* :mod:`~oognet.evaluation.predictions_file`: a predictions file scored on a dataset.
"""
