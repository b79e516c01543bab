#pragma once
// `rheovane-sim campaign SPEC.toml --out DIR`: runs a grid of DEM points (alone, or spread over
// the ranks of mpirun), one result file per point, and the campaign's points.csv and campaign.h5.
namespace rheovane::campaign::tools {

int campaign_main(int argc, char** argv);

}  // namespace rheovane::campaign::tools
