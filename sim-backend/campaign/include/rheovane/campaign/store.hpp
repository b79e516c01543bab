#pragma once
// A campaign's output folder. DIR/points/ID.h5 holds a point's series and DIR/points/ID.json its
// result, written last and renamed into place, so a point is done exactly when its JSON exists
// (and names the same identity): a killed campaign restarted with the same command runs only what
// is missing, and a changed spec never reuses a stale point. DIR/points.csv and DIR/campaign.h5
// (NeXus: one NXentry per point, a summary NXdata per set) are assembled from them at the end.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "rheovane/campaign/point.hpp"
#include "rheovane/campaign/spec.hpp"

namespace rheovane::campaign {

class CampaignStore {
 public:
  explicit CampaignStore(std::filesystem::path dir);
  const std::filesystem::path& dir() const { return dir_; }

  // Creates DIR and DIR/points; throws std::runtime_error saying what to do when it cannot.
  void prepare() const;
  // The point's stored result, when it is done with this very identity.
  std::optional<PointResult> load(const Point& p) const;
  void save(const CampaignSpec& spec, const Point& p, const PointRun& run) const;

  // The summary files from every stored point (all of `points` must be done).
  void write_points_csv(const CampaignSpec& spec, const std::vector<Point>& points) const;
  void write_campaign_h5(const CampaignSpec& spec, const std::vector<Point>& points) const;

 private:
  std::filesystem::path json_path(const Point& p) const;
  std::filesystem::path h5_path(const Point& p) const;
  std::filesystem::path dir_;
};

// A set: the points that differ only in the summary's x and the seed (e.g. one (e_g, e_b) pair).
struct SetSummary {
  std::string label;                 // the set's fixed values, "contact.e_g=0.9 contact.e_b=0.9"
  std::vector<double> x;             // sorted
  std::vector<double> value, error;  // mean over seeds, and its error from the points' errors
  std::vector<double> seed_sem;      // the seeds' spread: std / sqrt(n) (NaN with one seed)
  std::vector<std::size_t> seeds;
  std::vector<double> frequency, coordination, bottom_share, erot_over_etra;
};
std::vector<SetSummary> summarise(const CampaignSpec& spec, const std::vector<Point>& points,
                                  const std::vector<PointResult>& results);

}  // namespace rheovane::campaign
