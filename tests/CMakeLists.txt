# SPDX-License-Identifier: Apache-2.0
# Unit, kernel-vs-reference and CLI tests; all run on the PoCL CPU device, no GPU needed.
find_package(Catch2 REQUIRED)
include(Catch)

# Catch2's main, compiled once for both test programs.
add_library(fhd_catch_main OBJECT test_main.cpp)
target_link_libraries(fhd_catch_main PRIVATE Catch2::Catch2)
function(fhd_test_program name label)
  add_executable(${name} $<TARGET_OBJECTS:fhd_catch_main> ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/engine/src)
  target_compile_definitions(${name} PRIVATE
    FHD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FHD_BINARY_DIR="${PROJECT_BINARY_DIR}"
    CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS)
  target_link_libraries(${name} PRIVATE fhd_io Catch2::Catch2 OpenCL::OpenCL OpenCL::HeadersCpp)
  catch_discover_tests(${name} PROPERTIES LABELS ${label})
endfunction()
# unit: layouts, round trips, the reference against exact answers, progressive accumulation.
fhd_test_program(fhd_tests unit test_layouts.cpp test_roundtrip.cpp test_reference.cpp
                 test_progressive.cpp)
# kernels: every kernel set and stage against the scalar reference, the engine's API.
fhd_test_program(fhd_kernel_tests kernels test_kernels.cpp test_stages.cpp)

# Command-line behaviour: exit codes, messages, no output on failure.
add_executable(fhd_make_inputs make_inputs.cpp)
target_include_directories(fhd_make_inputs PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(fhd_make_inputs PRIVATE
  FHD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FHD_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(fhd_make_inputs PRIVATE fhd_io)
set(CLI_DIR ${PROJECT_BINARY_DIR}/cli-tests)
add_test(NAME cli.make_inputs COMMAND fhd_make_inputs ${CLI_DIR})
set_tests_properties(cli.make_inputs PROPERTIES FIXTURES_SETUP cli_inputs)

function(cli_test name code pattern)
  add_test(NAME cli.${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.sh ${code} "${pattern}"
                   ${CLI_DIR}/${name}.out.exr $<TARGET_FILE:fhdenoise> ${ARGN})
  set_tests_properties(cli.${name} PROPERTIES FIXTURES_REQUIRED cli_inputs)
endfunction()
# name, exit code, stderr must match, then the arguments (OUT is the output path).
cli_test(missing_file 66 "nosuch.exr: no such file" ${CLI_DIR}/nosuch.exr -o OUT)
cli_test(not_exr 66 "not_exr.exr: cannot open" ${CLI_DIR}/not_exr.exr -o OUT)
cli_test(truncated 65 "truncated.exr: cannot read the pixels" ${CLI_DIR}/truncated.exr -o OUT)
cli_test(no_beauty 65 "no_beauty.exr: no beauty layer found" ${CLI_DIR}/no_beauty.exr -o OUT)
cli_test(part_sizes 65 "is 8x6 at .0,0. but the beauty is 16x12 at .0,0.: every part must share the data window" ${CLI_DIR}/part_sizes.exr -o OUT)
add_test(NAME cli.uint_beauty COMMAND bash -c
  "d=$(mktemp -d) && $<TARGET_FILE:fhdenoise> ${CLI_DIR}/uint_beauty.exr -o $d/o.exr --radius 0 > /dev/null &&    /usr/bin/python3 -c \"import OpenImageIO as o; i=o.ImageInput.open('$d/o.exr'); s=i.spec(); p=i.read_image(o.FLOAT); assert s.channelformat(0)==o.FLOAT, s.channelformat(0); assert abs(float(p[3,4,0])-100.0)<1e-3, p[3,4]\"")
set_tests_properties(cli.uint_beauty PROPERTIES FIXTURES_REQUIRED cli_inputs)
# A first run, its kernels built with an empty PoCL cache, prints no compiler diagnostic on
# stderr (clang prints its "N warnings generated." there itself): the kernels compile clean.
add_test(NAME cli.first_build_quiet COMMAND bash -c
  "d=$(mktemp -d) && POCL_CACHE_DIR=$d $<TARGET_FILE:fhdenoise> ${PROJECT_SOURCE_DIR}/data/frames/room_frame_s0.exr -o $d/o.exr --spp 16 2> $d/err && cat $d/err && test -s $d/o.exr && ! grep -Eqi 'warning|error' $d/err")
cli_test(max_pixels 65 "declares 24x16 pixels, more than --max-pixels 100" ${CLI_DIR}/good.exr -o OUT --max-pixels 100)
# Headers that declare more than the file holds are refused before OpenEXR allocates for them.
set(REGRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions)
cli_test(header_attribute_size 65 "corrupt OpenEXR header: attribute .* declares 1664155648 bytes, more than the 3253-byte file holds" ${REGRESSIONS}/exr_attribute_size.exr -o OUT)
cli_test(header_chunk_buffer 65 "declares chunks of 1497386112 bytes for a 458758x4 image" ${REGRESSIONS}/exr_chunk_buffer.exr -o OUT)
cli_test(header_chlist 65 "attribute channels is a channel list of the wrong size" ${REGRESSIONS}/exr_chlist_size.exr -o OUT)
cli_test(header_chunk_table 65 "declares 16000 chunks, whose offsets alone need more than the 1631-byte file" ${REGRESSIONS}/huge_data_window.exr -o OUT --max-pixels 1000000000)
cli_test(header_max_pixels 65 "part 0 declares 16000x16000 pixels, more than --max-pixels 1000000" ${REGRESSIONS}/huge_data_window.exr -o OUT --max-pixels 1000000)
cli_test(deep 65 "deep.exr: part 0 is a deep image" ${CLI_DIR}/deep.exr -o OUT)
cli_test(output_not_exr 64 "out.jpg: a .jpg cannot hold the layers that pass through" ${CLI_DIR}/good.exr -o ${CLI_DIR}/out.jpg)
cli_test(output_bmp 64 "out.bmp: fhdenoise writes EXR, or with --no-passthrough the beauty alone as PNG, JPEG or TIFF; not a .bmp" ${CLI_DIR}/good.exr -o ${CLI_DIR}/out.bmp --no-passthrough)
cli_test(output_png_components 64 "out.png: a .png cannot hold the layers" ${CLI_DIR}/good.exr -o ${CLI_DIR}/out.png --no-passthrough --write-components)
# --no-passthrough to a PNG/JPEG: the beauty alone, 8-bit sRGB, equal to the EXR result encoded.
add_test(NAME cli.display_output COMMAND bash -c
  "d=$(mktemp -d) && in=${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr && $<TARGET_FILE:fhdenoise> $in -o $d/o.exr --no-passthrough > /dev/null &&    $<TARGET_FILE:fhdenoise> $in -o $d/o.png --no-passthrough | grep -q '8-bit sRGB' && $<TARGET_FILE:fhdenoise> $in -o $d/o.jpg --no-passthrough > /dev/null &&    /usr/bin/python3 -c \"import OpenImageIO as o, numpy as np; e=o.ImageBuf('$d/o.exr').get_pixels(o.FLOAT); p=o.ImageBuf('$d/o.png'); j=o.ImageBuf('$d/o.jpg'); assert p.spec().format==o.UINT8 and p.nchannels==4 and j.nchannels==3, (p.spec().format, p.nchannels, j.nchannels); x=np.clip(e[:,:,:3],0,1); s=np.where(x<=0.0031308,12.92*x,1.055*x**(1/2.4)-0.055); d=np.abs(p.get_pixels(o.FLOAT)[:,:,:3]-s).max(); assert d<=1.0/255, d; a=np.clip(e[:,:,3],0,1); assert np.abs(p.get_pixels(o.FLOAT)[:,:,3]-a).max()<=0.5/255+1e-6; print('ok', d)\" && ls -A $d | grep -c . | grep -qx 3")
# --write-doublings makes its folder.
add_test(NAME cli.doublings_folder_made COMMAND bash -c
  "d=$(mktemp -d) && $<TARGET_FILE:fhdenoise> ${PROJECT_SOURCE_DIR}/data/frames/room_frame_s0.exr ${PROJECT_SOURCE_DIR}/data/frames/room_frame_s1.exr --progressive -o $d/o.exr --write-doublings $d/new/sub > /dev/null && test -s $d/new/sub/progressive_2.exr && test -s $d/new/sub/accumulated_1.exr")
# Names with '#' or '@' are plain files when they exist as such; a long name still works.
add_test(NAME cli.hash_and_long_names COMMAND bash -c
  "d=$(mktemp -d) && cp ${CLI_DIR}/good.exr \"$d/shot#1@v2.exr\" && $<TARGET_FILE:fhdenoise> \"$d/shot#1@v2.exr\" -o \"$d/out#1@v2.exr\" --radius 2 > /dev/null && test -s \"$d/out#1@v2.exr\" && n=$(printf 'x%.0s' $(seq 240)).exr && $<TARGET_FILE:fhdenoise> ${CLI_DIR}/good.exr -o $d/$n --radius 2 > /dev/null && test -s $d/$n && test $(ls -A $d | wc -l) -eq 3")
set_tests_properties(cli.hash_and_long_names PROPERTIES FIXTURES_REQUIRED cli_inputs)
add_test(NAME cli.stale_temporaries COMMAND bash -c
  "d=$(mktemp -d) && touch -d '2 days ago' $d/.a.exr.tmp-AbC123.exr $d/.b.exr.tmp-4242-0.exr && touch $d/.c.exr.tmp-XyZ789.exr &&    $<TARGET_FILE:fhdenoise> ${CLI_DIR}/good.exr -o $d/out.exr --radius 2 > /dev/null && test -s $d/out.exr &&    test ! -e $d/.a.exr.tmp-AbC123.exr && test ! -e $d/.b.exr.tmp-4242-0.exr && test -e $d/.c.exr.tmp-XyZ789.exr")
set_tests_properties(cli.stale_temporaries PROPERTIES FIXTURES_REQUIRED cli_inputs)
cli_test(case_clash 65 "layer albedo .albedo. has channels albedo.R and albedo.r, which differ only in case" ${CLI_DIR}/case_clash.exr -o OUT)
cli_test(zero_normals 0 "192 surface pixels have a zero-length normal" ${CLI_DIR}/bad_normals.exr -o OUT EXPECT_OUTPUT)
cli_test(nan_normals 0 "1 non-finite guide samples .normal: 1.: those pixels are not guided" ${CLI_DIR}/bad_normals.exr -o OUT EXPECT_OUTPUT)
cli_test(nonfinite_strict 65 "non-finite samples in the input" ${CLI_DIR}/nonfinite.exr -o OUT --fail-on-nonfinite)
cli_test(unwritable 73 "does not exist" ${CLI_DIR}/good.exr -o ${CLI_DIR}/no/such/folder/out.exr)
cli_test(map_missing 65 "--map albedo=nosuch: no layer nosuch" ${CLI_DIR}/good.exr -o OUT --map albedo=nosuch)
set(FRAMES ${PROJECT_SOURCE_DIR}/data/frames)
cli_test(json_no_folder 73 "report.json: the folder .*no/such does not exist" ${FRAMES}/room_frame_s@.exr --frames 0-1 -o ${CLI_DIR}/seq.@.exr --json ${CLI_DIR}/no/such/report.json)
cli_test(json_is_folder 73 "is a folder" ${FRAMES}/room_frame_s@.exr --frames 0-1 -o ${CLI_DIR}/seq.@.exr --json ${CLI_DIR})
cli_test(max_error_nan 64 "--max-error must be a number" ${CLI_DIR}/good.exr -o OUT --ref ${CLI_DIR}/good.exr --max-error nan)
cli_test(stop_tau_d_nan 64 "--stop-tau-d must be finite" ${FRAMES}/room_frame_s0.exr ${FRAMES}/room_frame_s1.exr --progressive --stop-tau-d nan -o OUT)
cli_test(device_memory_negative 64 "--device-memory" ${CLI_DIR}/good.exr -o OUT --device-memory -1)
cli_test(map_sum_typo 65 "--map diffuse_light=ViewLayer.DiffDir\\+ViewLayer.DifInd: no layer ViewLayer.DifInd" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT "--map" "diffuse_light=ViewLayer.DiffDir+ViewLayer.DifInd")
cli_test(map_beauty_xyz 65 "beauty layer ViewLayer.Normal has no R, G and B channels" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT --map beauty=ViewLayer.Normal)
cli_test(bad_option 64 "--radius" ${CLI_DIR}/good.exr -o OUT --radius -3)
cli_test(unknown_option 64 "--frobnicate" ${CLI_DIR}/good.exr -o OUT --frobnicate)
cli_test(no_platform 69 "pocl-opencl-icd.*/etc/OpenCL/vendors" ${CLI_DIR}/good.exr -o OUT ENV:OCL_ICD_VENDORS=${CLI_DIR}/no-vendors)
cli_test(device_huge_index 69 "--device 99999999999999999999: no such device index .there are [0-9]+. .see fhdenoise devices." ${CLI_DIR}/good.exr -o OUT --device 99999999999999999999)
cli_test(cache_is_a_file 73 "POCL_CACHE_DIR=.*good.exr is not a folder: PoCL keeps its compiled kernels there" ${CLI_DIR}/good.exr -o OUT ENV:POCL_CACHE_DIR=${CLI_DIR}/good.exr)
cli_test(cache_cannot_be_made 73 "POCL_CACHE_DIR=.*/good.exr/sub does not exist and cannot be created" ${CLI_DIR}/good.exr -o OUT ENV:POCL_CACHE_DIR=${CLI_DIR}/good.exr/sub)
# Without a usable HOME, PoCL gets a private temporary cache (removed at exit), not a failure
# reported as "no OpenCL platform".
add_test(NAME cli.unusable_home COMMAND bash -c
  "d=$(mktemp -d) && touch $d/home && env -u XDG_CACHE_HOME HOME=$d/home TMPDIR=$d $<TARGET_FILE:fhdenoise> ${CLI_DIR}/good.exr -o $d/out.exr --radius 2 > /dev/null && test -s $d/out.exr && test $(ls -A $d | wc -l) -eq 2 && env -u XDG_CACHE_HOME -u HOME TMPDIR=$d $<TARGET_FILE:fhdenoise> ${CLI_DIR}/good.exr -o $d/out2.exr --radius 2 > /dev/null && test $(ls -A $d | wc -l) -eq 3")
set_tests_properties(cli.unusable_home PROPERTIES FIXTURES_REQUIRED cli_inputs)
cli_test(bad_device 69 "--device nosuchdevice: no OpenCL device matches" ${CLI_DIR}/good.exr -o OUT --device nosuchdevice)
cli_test(nonfinite_repaired 0 "3 non-finite input samples .beauty: 3. were excluded" ${CLI_DIR}/nonfinite.exr -o OUT EXPECT_OUTPUT)
cli_test(good 0 "" ${CLI_DIR}/good.exr -o OUT EXPECT_OUTPUT)
cli_test(alpha_without_progressive 0 "warning: --alpha has no effect without --progressive" ${CLI_DIR}/good.exr -o OUT --alpha 0.5 EXPECT_OUTPUT)
cli_test(frames_without_pattern 0 "warning: --frames has no effect: no INPUT is a frame pattern" ${CLI_DIR}/good.exr -o OUT --frames 1-3 EXPECT_OUTPUT)
set(FRAMES ${PROJECT_SOURCE_DIR}/data/frames)
cli_test(progressive_pattern 0 "frame 4 .*room_frame_s3.exr: tolerance scale 0.7071"
         ${FRAMES}/room_frame_s@.exr --frames 0-3 --progressive --progressive-mode frames -o OUT -v EXPECT_OUTPUT)
cli_test(progressive_mean_scale 0 "frame 4 .*room_frame_s3.exr: tolerance scale 1.0000"
         ${FRAMES}/room_frame_s@.exr --frames 0-3 --progressive -o OUT -v EXPECT_OUTPUT)
cli_test(progressive_list 0 "" ${FRAMES}/room_frame_s0.exr ${FRAMES}/room_frame_s1.exr
         --progressive --progressive-mode mean --alpha 0.25 --blend-from 2 -o OUT EXPECT_OUTPUT)
cli_test(progressive_alpha_negative 64 "--alpha: '-0.5' is not auto or a number in \\[0, 8\\]"
         ${FRAMES}/room_frame_s0.exr ${FRAMES}/room_frame_s1.exr --progressive --alpha -0.5 -o OUT)
cli_test(progressive_blend_from_one 64 "--blend-from: '1' is not auto or a number in \\[2, 100000\\]"
         ${FRAMES}/room_frame_s0.exr ${FRAMES}/room_frame_s1.exr --progressive --blend-from 1 -o OUT)
cli_test(progressive_no_match 66 "no file matches the pattern" "${CLI_DIR}/nothing.####.exr" --progressive -o OUT)
cli_test(progressive_bad_frames 64 "--frames 1-x" ${FRAMES}/room_frame_s@.exr --frames 1-x --progressive -o OUT)
cli_test(frames_float 64 "--frames 1e3: '1e3' is not a frame" ${FRAMES}/room_frame_s@.exr --frames 1e3 -o ${CLI_DIR}/seq.@.exr)
cli_test(frames_step_zero 64 "--frames 1-5x0: a step must be at least 1" ${FRAMES}/room_frame_s@.exr --frames 1-5x0 -o ${CLI_DIR}/seq.@.exr)
cli_test(frames_step_huge 64 "is not a frame, range or stepped range" ${FRAMES}/room_frame_s@.exr --frames 1-2x99999999999 -o ${CLI_DIR}/seq.@.exr)
cli_test(frames_too_many 64 "more than 1000000 frames" ${FRAMES}/room_frame_s@.exr --frames 1-1000000000 -o ${CLI_DIR}/seq.@.exr)
cli_test(progressive_missing_frame 66 "room_frame_s9.exr: no such file" ${FRAMES}/room_frame_s@.exr --frames 0,9 --progressive -o OUT)
cli_test(several_without_progressive 64 "need --progressive" ${FRAMES}/room_frame_s0.exr ${FRAMES}/room_frame_s1.exr -o OUT)
cli_test(accumulated_without_progressive 64 "need --progressive" ${CLI_DIR}/good.exr -o OUT --write-accumulated ${CLI_DIR}/acc.exr)
cli_test(max_error_ok 0 "" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT --ref ${PROJECT_SOURCE_DIR}/data/crops/room_ref1024.exr --max-error 1.0 EXPECT_OUTPUT)
cli_test(max_error_exceeded 1 "relMSE .* exceeds --max-error 0.001" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT --ref ${PROJECT_SOURCE_DIR}/data/crops/room_ref1024.exr --max-error 0.001 EXPECT_OUTPUT)
cli_test(max_error_without_ref 64 "--max-error needs --ref" ${CLI_DIR}/good.exr -o OUT --max-error 0.1)
cli_test(compare_sizes 65 "is 96x96 but the reference .*good.exr is 24x16" compare ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr ${CLI_DIR}/good.exr)
cli_test(compare_missing 66 "nosuch.exr: no such file" compare ${CLI_DIR}/good.exr ${CLI_DIR}/nosuch.exr)
add_test(NAME cli.compare_matches_skimage COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cross_check_metrics.py
         $<TARGET_FILE:fhdenoise> ${PROJECT_SOURCE_DIR}/data)
cli_test(denoise_word 0 "" denoise ${CLI_DIR}/good.exr -o OUT --radius 3 EXPECT_OUTPUT)
add_test(NAME cli.view_layers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/view_layers.py
         $<TARGET_FILE:fhdenoise> ${PROJECT_SOURCE_DIR}/data)
# Blender's compositor reads the output's view layers as the denoised images; skipped (77)
# where blender is not installed (CI does not install it).
# The Blender add-on denoises each saved frame (through the module when built, and the CLI).
add_test(NAME blender.addon COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/blender/addon.sh $<TARGET_FILE:fhdenoise>
         $<$<TARGET_EXISTS:fhd_python>:$<TARGET_FILE_DIR:fhd_python>>)
set_tests_properties(blender.addon PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME blender.reads_output COMMAND bash ${PROJECT_SOURCE_DIR}/bench/blender_check.sh $<TARGET_FILE:fhdenoise>)
set_tests_properties(blender.reads_output PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME cli.output_is_input COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/same_file.sh
         $<TARGET_FILE:fhdenoise> ${CLI_DIR}/good.exr)
set_tests_properties(cli.output_is_input PROPERTIES FIXTURES_REQUIRED cli_inputs)

add_test(NAME cli.info_json COMMAND bash -c
  "$<TARGET_FILE:fhdenoise> info --json ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr | /usr/bin/python3 -c 'import json,sys; d=json.load(sys.stdin); assert d[\"layout\"]==\"blender\", d; assert d[\"roles\"][\"diffuse_light\"]==\"ViewLayer.DiffDir\", d; assert d[\"roles\"][\"diffuse_indirect\"]==\"ViewLayer.DiffInd\", d; print(\"ok\")'")
add_test(NAME cli.devices COMMAND bash -c "$<TARGET_FILE:fhdenoise> devices | grep -q '^0: '")
add_test(NAME cli.help_lists_defaults COMMAND bash -c
  "h=$($<TARGET_FILE:fhdenoise> --help) && grep -q -- '--radius N .*0..64.*(default 10)' <<< \"$h\" && grep -q 'Exit codes: 0 ok, 1 --max-error exceeded, 64 usage' <<< \"$h\" && grep -q -- '--similarity full|geometry' <<< \"$h\" && ! grep -qE '\\b(INT|FLOAT|TEXT)\\b|\\{false\\}|:\\{' <<< \"$h\" && grep -qE '^  info +show the parts' <<< \"$h\" && $<TARGET_FILE:fhdenoise> denoise --help | grep -q -- '--view-layer NAME' && $<TARGET_FILE:fhdenoise> bench --help | grep -q -- '--compare-kernels'")
add_test(NAME cli.version COMMAND bash -c "v=$($<TARGET_FILE:fhdenoise> --version) && grep -qE '^fhdenoise ${PROJECT_VERSION} \\(commit [0-9a-f]{12}(-dirty)?|unknown\\)$' <<< \"$v\" && grep -q '^OpenImageIO [0-9]' <<< \"$v\" && grep -q '^OpenCL platform Portable Computing Language: OpenCL .* PoCL' <<< \"$v\"")
add_test(NAME cli.quiet COMMAND bash -c
  "d=$(mktemp -d) && $<TARGET_FILE:fhdenoise> ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o $d/o.exr -q > $d/stdout && test -s $d/o.exr && test ! -s $d/stdout && $<TARGET_FILE:fhdenoise> ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o $d/o.exr | grep -q 'wrote'")
# -v: the steps in the order they ran, adding up to the wall time.
add_test(NAME cli.verbose_timeline COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/verbose_timeline.py
         $<TARGET_FILE:fhdenoise> ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr)

add_test(NAME cli.install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/install.sh ${PROJECT_BINARY_DIR})

# An installed fhdenoise and add_subdirectory() serve a program outside the tree.
add_test(NAME package.consumer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh
         ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(package.consumer PROPERTIES TIMEOUT 900)

# The README's first command, on the bundled sample, as a new user runs it.
add_test(NAME readme.first_command COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/readme_first_command.sh
         ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(readme.first_command PROPERTIES TIMEOUT 900)  # it builds the CLI

# Frame sequences and the farm.
cli_test(sequence_needs_pattern 64 "several frames need an output pattern" "${FRAMES}/room_frame_s@.exr" --frames 0-2 -o ${CLI_DIR}/plain.exr)
add_test(NAME cli.sequence_report COMMAND bash -c
  "d=$(mktemp -d) && for k in 1 2 3; do cp ${FRAMES}/room_frame_s$k.exr $d/in.100$k.exr; done && echo bad > $d/in.1002.exr && \
   ! $<TARGET_FILE:fhdenoise> $d/in.####.exr -o $d/out.####.exr --frames 1001-1003 --continue-on-error --json $d/r.json > $d/stdout 2> $d/stderr && \
   grep -qx 'frame 1001: ok [0-9]* ms' $d/stdout && grep -qx 'frame 1002: failed' $d/stdout && grep -qx 'frame 1003: ok [0-9]* ms' $d/stdout && \
   grep -q '1 frame(s) failed: 1002' $d/stderr && \
   /usr/bin/python3 -c \"import json; r=json.load(open('$d/r.json')); assert r['failed']==[1002]; assert [f['status'] for f in r['frames']]==['ok','failed','ok']; assert 'filter' in r['frames'][0]['stages_ms']; assert r['frames'][0]['roles']['beauty']=='ViewLayer.Combined'\" && \
   test ! -e $d/out.1002.exr && $<TARGET_FILE:fhdenoise> $d/in.####.exr -o $d/out.####.exr --frames 1001 --skip-existing | grep -qx 'frame 1001: skipped' && \
   ! $<TARGET_FILE:fhdenoise> $d/in.####.exr -o $d/out.####.exr --frames 1001-1003 > $d/stop 2>/dev/null && ! grep -q 'frame 1003' $d/stop")
# --skip-existing redoes an output that does not read back whole (cut short, emptied).
add_test(NAME cli.skip_existing_incomplete COMMAND bash -c
  "d=$(mktemp -d) && cp ${FRAMES}/room_frame_s1.exr $d/in.1001.exr && cp ${FRAMES}/room_frame_s2.exr $d/in.1002.exr &&    $<TARGET_FILE:fhdenoise> $d/in.####.exr -o $d/out.####.exr --frames 1001-1002 > /dev/null &&    head -c 2000 $d/out.1001.exr > $d/cut && mv $d/cut $d/out.1001.exr && : > $d/out.1002.exr &&    $<TARGET_FILE:fhdenoise> $d/in.####.exr -o $d/out.####.exr --frames 1001-1002 --skip-existing > $d/stdout 2> $d/stderr &&    grep -qx 'frame 1001: ok [0-9]* ms' $d/stdout && grep -qx 'frame 1002: ok [0-9]* ms' $d/stdout &&    grep -q 'out.1001.exr exists but does not read back whole: redone' $d/stderr &&    $<TARGET_FILE:fhdenoise> $d/in.####.exr -o $d/out.####.exr --frames 1001-1002 --skip-existing | grep -qx 'frame 1002: skipped'")
add_test(NAME cli.interrupt COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/interrupt.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:fhdenoise>)
add_test(NAME farm.openjd COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/farm/openjd_test.sh
         ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} $<TARGET_FILE:fhdenoise>)
set_tests_properties(farm.openjd PROPERTIES TIMEOUT 900)
# 1000 frames through the job template, a worker killed with SIGKILL, the job run again.
add_test(NAME farm.killed_worker COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/farm/killed_worker.sh
         ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} $<TARGET_FILE:fhdenoise>)
set_tests_properties(farm.killed_worker PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)

add_test(NAME cli.bench_json COMMAND bash -c
  "cd ${PROJECT_SOURCE_DIR} && $<TARGET_FILE:fhdenoise> bench --size 64x48 --runs 3 --radius 3 --json - | tail -n 1 | /usr/bin/python3 -c \"import json,sys; d=json.load(sys.stdin); assert d['width']==64 and d['height']==48 and d['runs']==3, d; e=d['engine_ms']; assert 0 < e['min'] <= e['median'] <= e['max'], e; assert 'filter' in d['stages_ms'] and 'descriptor' in d['stages_ms'], d; assert 'prepare' in d['host_ms'] and d['host_ms']['prepare']['min'] >= 0, d; print('ok')\"")
# bench says how far it is: a line per run on stderr.
add_test(NAME cli.bench_progress COMMAND bash -c
  "cd ${PROJECT_SOURCE_DIR} && $<TARGET_FILE:fhdenoise> bench --size 64x48 --runs 3 --radius 3 2>&1 >/dev/null | grep -c '^fhdenoise bench: run [1-3] of 3: [0-9.]* ms$' | grep -qx 3")
add_test(NAME cli.bench_compare_kernels COMMAND bash -c
  "cd ${PROJECT_SOURCE_DIR} && $<TARGET_FILE:fhdenoise> bench data/crops/room_1spp_s0.exr --runs 1 --compare-kernels --json - | tail -n 1 | /usr/bin/python3 -c \"import json,sys; d=json.load(sys.stdin); g=d['agreement']; assert g['ok'] and g['fraction_over'] <= g['allowed_fraction'], g; assert d['kernels']=='fast' and d['naive']['engine_ms']['median'] > 0 and d['speedup'] > 0, d; assert d['tiles']==1 and d['device_bytes'] > 0 and d['peak_host_bytes'] > d['device_bytes'], d; print('ok', d['speedup'])\"")
cli_test(bad_kernels 64 "--kernels" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT --kernels quick)
cli_test(bad_blend_tile 64 "--blend-tile" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT --progressive --blend-tile -3)
cli_test(device_memory_too_small 64 "--device-memory 1 is too small" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT --device-memory 1)
cli_test(fast_radius_too_large 64 "--kernels fast takes --radius up to 24" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT --kernels fast --radius 25)
cli_test(large_radius_runs 0 "" ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr -o OUT --radius 64 EXPECT_OUTPUT)
cli_test(bench_bad_size 64 "--size 12by5" bench ${PROJECT_SOURCE_DIR}/data/crops/room_1spp_s0.exr --size 12by5)

# The Python module: the command line's result to the bit, from numpy arrays and from files.
if(TARGET fhd_python)
  add_test(NAME python.module COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_module.py
           $<TARGET_FILE:fhdenoise> ${PROJECT_SOURCE_DIR}/data)
  set_tests_properties(python.module PROPERTIES ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:fhd_python>")
endif()
# The wheel a user gets from `pip install .` (builds the libraries again: slow).
add_test(NAME python.pip_install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python/pip_install.sh
         ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(python.pip_install PROPERTIES TIMEOUT 1200 LABELS "python;slow")

# Labels (ctest -L): unit and kernels (above), cli, farm, package, python, blender; slow for
# the tests that build the project again or run a farm job.
get_property(fhd_all_tests DIRECTORY PROPERTY TESTS)
foreach(t ${fhd_all_tests})
  string(REGEX REPLACE "\\..*" "" group "${t}")
  if(group STREQUAL "readme")
    set(group cli)
  endif()
  set_property(TEST ${t} APPEND PROPERTY LABELS ${group})
endforeach()
set_property(TEST readme.first_command farm.openjd farm.killed_worker package.consumer
             APPEND PROPERTY LABELS slow)
