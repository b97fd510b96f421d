# An Open Job Description template (the format AWS Deadline Cloud runs; openjd-cli runs it
# locally), printed by `celwater farm`. Step Frames: one task per chunk of ChunkSize frames, each
# writing its frames' files, USD value clips and records into OutDir (a task costs its own frames;
# a killed task run again redoes only its unfinished frames). Step Finish: every frame present and
# whole by its hash (else it fails naming the frames), then the stage and manifest.json, written
# from the records without evaluating a frame. The same bytes as one `celwater render --usd-mode clips`.
specificationVersion: 'jobtemplate-2023-09'
extensions: [TASK_CHUNKING]
name: 'celwater ocean'
parameterDefinitions:
  - name: Celwater
    type: STRING
    default: 'celwater'
    description: The celwater binary (a command on PATH, or an absolute path).
  - name: JobFile
    type: STRING
    default: 'examples/ocean.json'
    description: The celwater job (JSON), an absolute path.
  - name: OutDir
    type: STRING
    default: 'out/ocean-farm'
    description: The output folder every task writes into, an absolute path.
  - name: Frames
    type: STRING
    default: '1001-1024'
    description: Frames to render, of the job's (an OpenJD range expression, e.g. 1001-1100).
  - name: ChunkSize
    type: INT
    default: 6
    minValue: 1
    description: Frames per task.
steps:
  - name: Frames
    parameterSpace:
      taskParameterDefinitions:
        - name: Frames
          type: CHUNK[INT]
          range: '{{Param.Frames}}'
          chunks:
            defaultTaskCount: '{{Param.ChunkSize}}'
            rangeConstraint: CONTIGUOUS
    script:
      actions:
        onRun:
          command: '{{Param.Celwater}}'
          args: ['render', '{{Param.JobFile}}', '--out', '{{Param.OutDir}}', '--usd-mode', 'clips',
                 '--frames', '{{Task.Param.Frames}}', '--resume']
  - name: Finish
    dependencies:
      - dependsOn: Frames
    script:
      actions:
        onRun:
          command: '{{Param.Celwater}}'
          args: ['farm', '{{Param.JobFile}}', '--out', '{{Param.OutDir}}', '--finish']
