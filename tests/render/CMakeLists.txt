# Renderer tests (label render): analytic scenes on PoCL, accumulation and reset rules,
# host double reference vs device, every kernel variant.
spmmrt_add_test(test_render_analytic SOURCES test_render_analytic.cpp LIBS spmmrt_render LABELS render)
spmmrt_add_test(test_render_rules SOURCES test_render_rules.cpp LIBS spmmrt_render LABELS render)
spmmrt_add_test(test_render_accumulation SOURCES test_accumulation.cpp LIBS spmmrt_render LABELS render)
spmmrt_add_test(test_render_spmm SOURCES test_render_spmm.cpp LIBS spmmrt_render LABELS render)
spmmrt_add_test(test_render_wavefront SOURCES test_render_wavefront.cpp LIBS spmmrt_render LABELS render)
