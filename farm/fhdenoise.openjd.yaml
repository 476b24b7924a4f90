# SPDX-License-Identifier: Apache-2.0
# Open Job Description job template: denoise a frame sequence with fhdenoise, one task per
# chunk of frames. Runs on AWS Deadline Cloud farms and locally with `openjd run`
# (docs/farm.md). Every task is `fhdenoise IN -o OUT --frames A-B --skip-existing`, so a
# retried or resumed task redoes only the frames it has not written.
specificationVersion: jobtemplate-2023-09
name: fhdenoise {{Param.InputPattern}}
description: Denoise a sequence of multilayer EXR AOV stacks with fhdenoise.
parameterDefinitions:
  - name: InputPattern
    type: STRING
    description: Input frames, e.g. /shots/sh010/beauty.####.exr (#### = 4 digits, %04d also works)
  - name: OutputPattern
    type: STRING
    description: Output frames, e.g. /shots/sh010/denoised.####.exr
  - name: FirstFrame
    type: INT
    default: 1
  - name: LastFrame
    type: INT
    default: 1
  - name: ChunkSize
    type: INT
    description: Frames per task; the device and kernels are set up once per task.
    default: 10
    minValue: 1
  - name: Device
    type: STRING
    description: OpenCL device (index, name substring, cpu or gpu); empty for the default.
    default: ""
  - name: ExtraArgs
    type: STRING
    description: More fhdenoise options, e.g. --write-components --radius 8
    default: ""
  - name: ReportFolder
    type: STRING
    description: When set, each task writes its JSON report (every frame, ok or skipped) to FOLDER/chunk_<first frame>.json.
    default: ""
  - name: Fhdenoise
    type: STRING
    description: The fhdenoise executable (a path, or a name on the worker's PATH).
    default: fhdenoise
steps:
  - name: Denoise
    parameterSpace:
      taskParameterDefinitions:
        - name: ChunkStart
          type: INT
          range: "{{Param.FirstFrame}}-{{Param.LastFrame}}:{{Param.ChunkSize}}"
    script:
      actions:
        onRun:
          command: bash
          args: ["{{Task.File.Run}}"]
      embeddedFiles:
        - name: Run
          type: TEXT
          data: |
            set -euo pipefail
            start={{Task.Param.ChunkStart}}
            end=$(( start + {{Param.ChunkSize}} - 1 ))
            if [ "$end" -gt {{Param.LastFrame}} ]; then end={{Param.LastFrame}}; fi
            device='{{Param.Device}}'
            reports='{{Param.ReportFolder}}'
            exec '{{Param.Fhdenoise}}' '{{Param.InputPattern}}' -o '{{Param.OutputPattern}}' \
              --frames "$start-$end" --skip-existing ${device:+--device "$device"} \
              ${reports:+--json "$reports/chunk_$start.json"} {{Param.ExtraArgs}}
